r"""Rotor-effective wind-speed estimator: ROSCO's extended Kalman filter on the paper's rotor.

The estimator sees what a turbine controller sees: the measured rotor speed omega_r and the
commands it sent (pitch theta_ref, generator torque T_g,ref), never the wind.  It is the
extended Kalman filter of ROSCO's wind speed estimator (``WE_Mode = 2``, subroutine
``WindSpeedEstimator`` of ROSCO's ``ControllerBlocks.f90``; Abbas et al. 2022, "A reference
open-source controller for fixed and floating offshore wind turbines", Wind Energ. Sci. 7,
53-73; the same idea as Østergaard, Brath & Stoustrup 2007, "Estimation of effective wind
speed", J. Phys.: Conf. Ser. 75, 012082), with ROSCO's constants, on this plant's rotor:

* **State** x = [omega_r, v_t, v_m]: rotor speed, turbulent and mean wind; the estimate is
  v_hat = v_m + v_t.
* **Model** (one-mass drive train, eqs 1-3 and 8-9 with the shaft rigid):

  .. math::

      \dot\omega_r = \frac{T_r(\omega_r, \theta, v) - N_g T_g}{J}, \quad
      \dot v_t = -\frac{\pi v_m}{2L} v_t + w_t, \quad \dot v_m = w_m,

  with T_r = P_r / omega_r of eqs (1)-(2), C_p(lambda, theta) of eq. (3) (not a table),
  J = J_r + N_g^2 J_g from config/turbine.yaml, L = 6 R the turbulence length scale, and
  process noise intensities Q = diag(Q11, pi v_m^3 Ti^2 / L, Q33) (the v_t process is a
  first-order turbulence model of variance (Ti v_m)^2).
* **Measurement** y = omega_r with variance R_m.
* **Pitch and torque**: the plant measures neither, so by default the actuator models of
  eqs (15) and (17) run on the saturated commands, and the filter uses the mean of their
  outputs over the period; ``actuator_model: false`` takes the commands as they are
  (ROSCO takes its own pitch command as the measured pitch).

Discretisation, at the control period T: Euler prediction of the state (as ROSCO),
P <- Phi P Phi^T + T Q with Phi = I + T F, then the measurement update.  Two differences
from ROSCO's code: F is the exact Jacobian of the model (ROSCO interpolates a table of
first-order poles for dT_r/domega and drops dC_p/dlambda in dT_r/dv), and the covariance
update is the standard discrete one (ROSCO's adds -K R_m K^T inside the prediction).

Neglected by the model and therefore seen as wind: the shaft torsion, the tower's motion
(the estimate is a relative, rotor-effective wind v_w - d(xi)/dt, eq. 14), and friction and
disturbance (eq. 19, d(t)) when the scenario has uncertainty.
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vswt_common.parameters import param

__all__ = ['WindEstimatorParameters', 'WindSpeedEstimator', 'load_wind_estimator_parameters',
           'power_coefficient_and_slope']


@dataclass(frozen=True)
class WindEstimatorParameters:
    """Settings of the wind-speed EKF (values: config/wind_measurement.yaml).

    Each field is a ROS parameter ``wind_estimator.<field>`` of the ``wind_estimator`` node,
    its doc, unit and range given by :func:`~vswt_common.parameters.param` (the one
    definition); all are required, so the file is their only source. Read them with
    :func:`load_wind_estimator_parameters`, which checks them as the launcher does.
    """

    PARAM_PREFIX: ClassVar[str] = 'wind_estimator.'

    turbulence_length_scale_radii: float = param(
        None, 'L / R of the turbulence model (ROSCO: 6)', minimum=0.0,
        exclusive_minimum=True, kind='float')
    turbulence_intensity: float = param(
        None, 'Ti of the turbulence model (ROSCO: 0.18)', minimum=0.0, exclusive_minimum=True,
        kind='float')
    rotor_speed_process_noise: float = param(
        None, 'Q11 of the EKF', unit='(rad/s)^2/s', minimum=0.0, kind='float')
    mean_wind_process_noise: float = param(
        None, 'Q33 of the EKF', unit='(m/s)^2/s', minimum=0.0, kind='float')
    measurement_noise: float = param(
        None, 'R_m, variance of the rotor-speed measurement', unit='(rad/s)^2', minimum=0.0,
        exclusive_minimum=True, kind='float')
    initial_variances: tuple = param(
        None, 'diagonal of P(0) (omega_r, v_t, v_m)', minimum=0.0, length=3,
        kind='float_list')
    initial_wind_speed: float = param(
        None, 'v_m(0) of the EKF', unit='m/s', minimum=0.0, exclusive_minimum=True,
        kind='float')
    min_wind_speed: float = param(
        None, 'floor of the wind the model is evaluated at', unit='m/s', minimum=0.0,
        exclusive_minimum=True, kind='float')
    actuator_model: bool = param(
        None, 'run the actuator models of eqs (15), (17) on the commands (true) or take the '
        'commands as measured', kind='bool')


def load_wind_estimator_parameters(path=None, overrides=None):
    """Read :class:`WindEstimatorParameters` from config/wind_measurement.yaml.

    Parameters and errors are those of
    :func:`vswt_plant.anemometer.load_anemometer_parameters`.
    """
    from vswt_common.wind_measurement import load_settings
    return load_settings(WindEstimatorParameters, 'wind_estimator', path, overrides)


def power_coefficient_and_slope(tip_speed_ratio, pitch_deg):
    """C_p(lambda, theta) of eq. (3) and its partial dC_p/dlambda, as floats.

    Parameters
    ----------
    tip_speed_ratio : float
        lambda [-].
    pitch_deg : float
        theta [deg].

    Returns
    -------
    cp, dcp_dlambda : float

    """
    dth = float(pitch_deg) - 2.0
    amp = 0.5 - 0.0167 * dth
    period = 18.0 - 0.3 * dth
    arg = math.pi * (tip_speed_ratio + 0.1) / period
    cp = amp * math.sin(arg) - 0.00184 * (tip_speed_ratio - 3.0) * dth
    slope = amp * math.cos(arg) * math.pi / period - 0.00184 * dth
    return cp, slope


class WindSpeedEstimator:
    """The EKF of the module notes, stepped once per control period.

    Parameters
    ----------
    estimator : WindEstimatorParameters
    turbine : TurbineParameters
    period : float
        Control period T [s].

    Attributes
    ----------
    state : ndarray, shape (3,)
        [omega_r (rad/s), v_t (m/s), v_m (m/s)] after the last step.
    covariance : ndarray, shape (3, 3)
    pitch_deg, torque : float
        Pitch [deg] and generator torque [N m] the model used over the last period.

    """

    def __init__(self, estimator, turbine, period):
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0 [s]')
        self.params = estimator
        self.turbine = p = turbine
        self.period = T = float(period)
        self.inertia = p.rotor_inertia + p.gear_ratio ** 2 * p.generator_inertia
        self.length_scale = estimator.turbulence_length_scale_radii * p.rotor_radius
        self._c = 0.5 * p.air_density * math.pi * p.rotor_radius ** 2
        self._min_speed = max(0.25 * p.min_generator_speed / p.gear_ratio,
                              p.min_rotor_speed_for_aero)
        # Exact zero-order-hold discretisation of the actuators, eqs (15) and (17).
        from scipy.linalg import expm
        wn, zeta = p.pitch_natural_frequency, p.pitch_damping_ratio
        a = np.array([[0.0, 1.0, 0.0], [-wn * wn, -2.0 * zeta * wn, wn * wn], [0.0, 0.0, 0.0]])
        phi = expm(a * T)
        self._pitch_phi = phi[:2, :2]
        self._pitch_gamma = phi[:2, 2]
        self._torque_decay = math.exp(-T / p.generator_time_constant)
        self._pitch = np.zeros(2)            # [theta (deg), dtheta/dt (deg/s)]
        self._torque_state = 0.0
        self.pitch_deg = 0.0
        self.torque = 0.0
        self.state = np.array([0.0, 0.0, estimator.initial_wind_speed])
        self.covariance = np.diag(estimator.initial_variances)
        self._started = False

    @property
    def wind_speed(self):
        """The estimate v_hat = v_m + v_t [m/s]."""
        return float(self.state[1] + self.state[2])

    def aerodynamic_torque(self, rotor_speed, wind_speed, pitch_deg):
        """T_r and its partials dT_r/domega_r, dT_r/dv at the model's operating point."""
        w = max(float(rotor_speed), self._min_speed)
        v = max(float(wind_speed), self.params.min_wind_speed)
        lam = w * self.turbine.rotor_radius / v
        cp, slope = power_coefficient_and_slope(lam, pitch_deg)
        c, r = self._c, self.turbine.rotor_radius
        torque = c * v ** 3 * cp / w
        d_omega = c * v * v * (slope * r * w - cp * v) / (w * w)
        d_wind = c * (3.0 * v * v * cp / w - v * r * slope)
        return torque, d_omega, d_wind

    def _actuators(self, pitch_ref_deg, torque_ref):
        """Advance the actuator models over the period; return their mean outputs."""
        p = self.turbine
        pitch_ref = min(max(float(pitch_ref_deg), p.min_pitch_deg), p.max_pitch_deg)
        tmax = p.max_generator_torque
        torque_ref = min(max(float(torque_ref), -tmax), tmax)
        if not self.params.actuator_model:
            return pitch_ref, torque_ref
        start_pitch, start_torque = self._pitch[0], self._torque_state
        self._pitch = self._pitch_phi @ self._pitch + self._pitch_gamma * pitch_ref
        self._torque_state = torque_ref + (start_torque - torque_ref) * self._torque_decay
        return (0.5 * (start_pitch + float(self._pitch[0])),
                0.5 * (start_torque + self._torque_state))

    def step(self, rotor_speed, pitch_ref_deg=None, generator_torque_ref=None):
        """Advance to the next step with its measured rotor speed; return v_hat [m/s].

        Parameters
        ----------
        rotor_speed : float
            omega_r measured at this step [rad/s].
        pitch_ref_deg, generator_torque_ref : float, optional
            The command held over the period that ended at this step (theta_ref in deg,
            T_g,ref in N m, generator side).  At the first step (no command yet) they are
            ignored: the filter only takes the measurement.

        Returns
        -------
        float
            v_hat at this step [m/s].

        """
        y = float(rotor_speed)
        if not math.isfinite(y):
            raise ValueError(f'rotor speed {rotor_speed!r} must be finite')
        est = self.params
        x = self.state
        P = self.covariance
        if not self._started:
            self._started = True
            x[0] = y
        else:
            if pitch_ref_deg is None or generator_torque_ref is None:
                raise ValueError('after the first step the command of the last period is '
                                 'needed (pitch_ref_deg, generator_torque_ref)')
            pitch, torque = self._actuators(pitch_ref_deg, generator_torque_ref)
            self.pitch_deg, self.torque = pitch, torque
            T = self.period
            omega, v_t, v_m = float(x[0]), float(x[1]), float(x[2])
            v_m_model = max(v_m, est.min_wind_speed)
            tr, d_omega, d_wind = self.aerodynamic_torque(omega, v_t + v_m, pitch)
            decay_rate = math.pi * v_m_model / (2.0 * self.length_scale)
            J = self.inertia
            F = np.array([[d_omega / J, d_wind / J, d_wind / J],
                          [0.0, -decay_rate, -math.pi * v_t / (2.0 * self.length_scale)],
                          [0.0, 0.0, 0.0]])
            Q = np.diag([est.rotor_speed_process_noise,
                         math.pi * v_m_model ** 3 * est.turbulence_intensity ** 2
                         / self.length_scale,
                         est.mean_wind_process_noise])
            x = x + T * np.array([(tr - self.turbine.gear_ratio * torque) / J,
                                  -decay_rate * v_t, 0.0])
            phi = np.eye(3) + T * F
            P = phi @ P @ phi.T + T * Q
        s = P[0, 0] + est.measurement_noise
        gain = P[:, 0] / s
        x = x + gain * (y - x[0])
        P = P - np.outer(gain, P[0, :])
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(x)):
            raise ValueError(f'wind estimator state is no longer finite: {x.tolist()}')
        self.state = x
        self.covariance = P
        return self.wind_speed

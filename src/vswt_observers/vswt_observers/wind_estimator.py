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

A step is one call of the compiled kernel ``_ekf_step`` (numba, see :mod:`vswt_common.jit`)
on the estimator's float64 buffer, with the arithmetic of the former numpy code: the 3x3
products as numpy's matmul computes them here (OpenBLAS: fused multiply-adds in the order
k = 0, 1, 2), ``v ** 3`` as a call of ``pow`` (checked by tests/unit/test_kernels_observers.py).

Neglected by the model and therefore seen as wind: the shaft torsion, the tower's motion
(the estimate is a relative, rotor-effective wind v_w - d(xi)/dt, eq. 14), and friction and
disturbance (eq. 19, d(t)) when the scenario has uncertainty.
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vswt_common.jit import kernel, python_function
from vswt_common.parameters import param
from vswt_plant.aero import power_coefficient_and_slope_scalar

from .integration import fma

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
    return power_coefficient_and_slope_scalar(float(tip_speed_ratio), float(pitch_deg))


# Layout of the estimator kernel's parameter array (built once by WindSpeedEstimator).
(_RADIUS, _AERO, _MIN_SPEED, _MIN_WIND, _INERTIA, _LENGTH, _GEAR, _PERIOD, _Q11, _TI2,
 _Q33, _RM, _MIN_PITCH, _MAX_PITCH, _MAX_TORQUE, _ACTUATORS, _TORQUE_DECAY, _PHI00, _PHI01,
 _PHI10, _PHI11, _GAMMA0, _GAMMA1, _CUBE) = range(24)
_PARAMS_SIZE = 24
# Entries of the actuator array: the pitch model's [theta, dtheta/dt], the torque model's
# state, and the mean pitch and torque the filter used over the last period.
_ACT_PITCH, _ACT_RATE, _ACT_TORQUE, _ACT_MEAN_PITCH, _ACT_MEAN_TORQUE = range(5)
# The estimator's float64 buffer, one array handed to the kernel: the state x (3), the
# covariance P (3 x 3), the actuator array (5), the parameters and a scratch of 4 x 3 x 3.
_B_X, _B_P, _B_ACT, _B_PRM, _B_WORK = 0, 3, 12, 17, 17 + _PARAMS_SIZE
_BUFFER_SIZE = _B_WORK + 36


@kernel(inline='always')
def _buffer_views(buf):
    """x, P, act, prm, work: the views of the estimator's buffer (layout above)."""
    return (buf[_B_X:_B_P], buf[_B_P:_B_ACT].reshape((3, 3)), buf[_B_ACT:_B_PRM],
            buf[_B_PRM:_B_WORK], buf[_B_WORK:_BUFFER_SIZE].reshape((4, 3, 3)))


@kernel(inline='always')
def _aerodynamic_torque(prm, rotor_speed, wind_speed, pitch_deg):
    """T_r and its partials dT_r/domega_r, dT_r/dv (see WindSpeedEstimator's method)."""
    w = rotor_speed
    if prm[_MIN_SPEED] > w:              # max(w, min_speed), as Python's max
        w = prm[_MIN_SPEED]
    v = wind_speed
    if prm[_MIN_WIND] > v:
        v = prm[_MIN_WIND]
    r = prm[_RADIUS]
    lam = w * r / v                                                          # eq. (4)
    cp, slope = power_coefficient_and_slope_scalar(lam, pitch_deg)
    c = prm[_AERO]
    torque = c * v ** prm[_CUBE] * cp / w         # eqs (1)-(2); pow at run time, as CPython
    d_omega = c * v * v * (slope * r * w - cp * v) / (w * w)
    d_wind = c * (3.0 * v * v * cp / w - v * r * slope)
    return torque, d_omega, d_wind


@kernel(inline='always')
def _gemm3(a, b, b_transposed, out):
    """out = a @ b (or a @ b.T) for 3x3 matrices, in the arithmetic of numpy's matmul here.

    numpy hands 3x3 products to OpenBLAS, whose kernel accumulates each entry with fused
    multiply-adds in the order k = 0, 1, 2 onto a zero: out_ij = fma(a_i2, b_2j,
    fma(a_i1, b_1j, a_i0 b_0j)) + 0.
    """
    for i in range(3):
        for j in range(3):
            if b_transposed:
                s = a[i, 0] * b[j, 0]
                s = fma(a[i, 1], b[j, 1], s)
                s = fma(a[i, 2], b[j, 2], s)
            else:
                s = a[i, 0] * b[0, j]
                s = fma(a[i, 1], b[1, j], s)
                s = fma(a[i, 2], b[2, j], s)
            out[i, j] = s + 0.0


@kernel
def _ekf_step(buf, y, pitch_ref, torque_ref, predict):
    """One step of the EKF (module notes) in place; see WindSpeedEstimator.step.

    Parameters
    ----------
    buf : ndarray, shape (_BUFFER_SIZE,)
        The estimator's buffer: x = [omega_r, v_t, v_m] and P, updated only if the new x
        is finite; the actuator states and the mean pitch and torque of the period; the
        parameters; a scratch whose row work[3, 0] receives the new x (also when it is
        not finite).
    y : float
        Measured omega_r [rad/s].
    pitch_ref, torque_ref : float
        Command of the last period [deg, N m] (used if ``predict``).
    predict : bool
        Run the actuators and the prediction before the measurement update.

    Returns
    -------
    bool
        Whether the new state is finite (and was stored).
    """
    x, P, act, prm, work = _buffer_views(buf)
    xn = work[3, 0]
    phi, M, Pn = work[0], work[1], work[2]
    if predict:
        # actuators, eqs (15) and (17), on the saturated command (Python's min/max order)
        lo, hi, tmax = prm[_MIN_PITCH], prm[_MAX_PITCH], prm[_MAX_TORQUE]
        pr = lo if lo > pitch_ref else pitch_ref
        pr = hi if hi < pr else pr
        tq = -tmax if -tmax > torque_ref else torque_ref
        tq = tmax if tmax < tq else tq
        if prm[_ACTUATORS] != 0.0:
            start_pitch, start_torque = act[_ACT_PITCH], act[_ACT_TORQUE]
            p0, p1 = act[_ACT_PITCH], act[_ACT_RATE]
            # Phi @ [theta, dtheta] as numpy's matmul computes it here (OpenBLAS gemv:
            # fma(Phi_i0, p0, Phi_i1 p1) onto a zero), then + Gamma theta_ref
            n0 = (fma(prm[_PHI00], p0, prm[_PHI01] * p1) + 0.0) + prm[_GAMMA0] * pr
            n1 = (fma(prm[_PHI10], p0, prm[_PHI11] * p1) + 0.0) + prm[_GAMMA1] * pr
            act[_ACT_PITCH], act[_ACT_RATE] = n0, n1
            act[_ACT_TORQUE] = tq + (start_torque - tq) * prm[_TORQUE_DECAY]
            pitch = 0.5 * (start_pitch + n0)
            torque = 0.5 * (start_torque + act[_ACT_TORQUE])
        else:
            pitch, torque = pr, tq
        act[_ACT_MEAN_PITCH], act[_ACT_MEAN_TORQUE] = pitch, torque
        T = prm[_PERIOD]
        omega, v_t, v_m = x[0], x[1], x[2]
        v_m_model = prm[_MIN_WIND] if prm[_MIN_WIND] > v_m else v_m
        tr, d_omega, d_wind = _aerodynamic_torque(prm, omega, v_t + v_m, pitch)
        length = prm[_LENGTH]
        decay_rate = math.pi * v_m_model / (2.0 * length)
        J = prm[_INERTIA]
        # Phi = I + T F, F the Jacobian of the model
        phi[0, 0] = 1.0 + T * (d_omega / J)
        phi[0, 1] = 0.0 + T * (d_wind / J)
        phi[0, 2] = 0.0 + T * (d_wind / J)
        phi[1, 0] = 0.0 + T * 0.0
        phi[1, 1] = 1.0 + T * -decay_rate
        phi[1, 2] = 0.0 + T * (-math.pi * v_t / (2.0 * length))
        phi[2, 0] = 0.0 + T * 0.0
        phi[2, 1] = 0.0 + T * 0.0
        phi[2, 2] = 1.0 + T * 0.0
        # Euler prediction of the state
        xn[0] = x[0] + T * ((tr - prm[_GEAR] * torque) / J)
        xn[1] = x[1] + T * (-decay_rate * v_t)
        xn[2] = x[2] + T * 0.0
        # P <- Phi P Phi^T + T Q, Q = diag(Q11, pi v_m^3 Ti^2 / L, Q33)
        _gemm3(phi, P, False, M)
        _gemm3(M, phi, True, Pn)
        q = (prm[_Q11], math.pi * v_m_model ** prm[_CUBE] * prm[_TI2] / length, prm[_Q33])
        for i in range(3):
            for j in range(3):
                Pn[i, j] = Pn[i, j] + T * (q[i] if i == j else 0.0)
    else:
        for i in range(3):
            xn[i] = x[i]
            for j in range(3):
                Pn[i, j] = P[i, j]
    # measurement update, y = omega_r
    s = Pn[0, 0] + prm[_RM]
    g0, g1, g2 = Pn[0, 0] / s, Pn[1, 0] / s, Pn[2, 0] / s
    innovation = y - xn[0]
    xn[0] = xn[0] + g0 * innovation
    xn[1] = xn[1] + g1 * innovation
    xn[2] = xn[2] + g2 * innovation
    gain = (g0, g1, g2)
    for i in range(3):
        for j in range(3):
            M[i, j] = Pn[i, j] - gain[i] * Pn[0, j]
    for i in range(3):
        if not math.isfinite(xn[i]):
            return False
    for i in range(3):
        x[i] = xn[i]
        for j in range(3):
            P[i, j] = 0.5 * (M[i, j] + M[j, i])
    return True


#: The kernel of :meth:`WindSpeedEstimator.step` on :attr:`WindSpeedEstimator.buffer`.
ekf_step = _ekf_step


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
        [omega_r (rad/s), v_t (m/s), v_m (m/s)] after the last step (updated in place;
        assigning copies into it).
    covariance : ndarray, shape (3, 3)
        Likewise.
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
        self._buf = np.zeros(_BUFFER_SIZE)
        x, P, self._actuator_state, prm, self._work = python_function(_buffer_views)(self._buf)
        prm[_RADIUS], prm[_AERO] = p.rotor_radius, self._c
        prm[_MIN_SPEED], prm[_MIN_WIND] = self._min_speed, estimator.min_wind_speed
        prm[_INERTIA], prm[_LENGTH] = self.inertia, self.length_scale
        prm[_GEAR], prm[_PERIOD] = p.gear_ratio, T
        prm[_Q11] = estimator.rotor_speed_process_noise
        prm[_TI2] = estimator.turbulence_intensity ** 2
        prm[_Q33], prm[_RM] = estimator.mean_wind_process_noise, estimator.measurement_noise
        prm[_MIN_PITCH], prm[_MAX_PITCH] = p.min_pitch_deg, p.max_pitch_deg
        prm[_MAX_TORQUE] = p.max_generator_torque
        prm[_ACTUATORS] = bool(estimator.actuator_model)
        prm[_TORQUE_DECAY] = self._torque_decay
        prm[_PHI00:_PHI11 + 1] = self._pitch_phi.ravel()
        prm[_GAMMA0:_GAMMA1 + 1] = self._pitch_gamma
        prm[_CUBE] = 3.0                 # an array entry: the kernel calls pow, as CPython
        self._params = prm
        x[:] = 0.0, 0.0, estimator.initial_wind_speed
        P[:] = np.diag(np.asarray(estimator.initial_variances, dtype=float))
        self._state, self._covariance = x, P
        self._started = False

    def divergence_message(self) -> str:
        """Return the error of a step whose state is no longer finite."""
        return f'wind estimator state is no longer finite: {self._work[3, 0].tolist()}'

    @property
    def buffer(self) -> np.ndarray:
        """Buffer :func:`ekf_step` advances in place (:attr:`state` is a view of it)."""
        return self._buf

    @property
    def state(self):
        """[omega_r (rad/s), v_t (m/s), v_m (m/s)] after the last step, shape (3,)."""
        return self._state

    @state.setter
    def state(self, value):
        self._state[:] = value

    @property
    def covariance(self):
        """P after the last step, shape (3, 3)."""
        return self._covariance

    @covariance.setter
    def covariance(self, value):
        self._covariance[:] = value

    @property
    def pitch_deg(self):
        """Pitch [deg] the model used over the last period (0 before the first command)."""
        return float(self._actuator_state[_ACT_MEAN_PITCH])

    @property
    def torque(self):
        """Generator torque [N m] the model used over the last period."""
        return float(self._actuator_state[_ACT_MEAN_TORQUE])

    @property
    def wind_speed(self):
        """The estimate v_hat = v_m + v_t [m/s]."""
        return float(self.state[1] + self.state[2])

    def aerodynamic_torque(self, rotor_speed, wind_speed, pitch_deg):
        """T_r and its partials dT_r/domega_r, dT_r/dv at the model's operating point."""
        return _aerodynamic_torque(self._params, float(rotor_speed), float(wind_speed),
                                   float(pitch_deg))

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
        x = self._state
        if not self._started:
            self._started = True
            x[0] = y
            predict, pitch_ref, torque_ref = False, 0.0, 0.0
        else:
            if pitch_ref_deg is None or generator_torque_ref is None:
                raise ValueError('after the first step the command of the last period is '
                                 'needed (pitch_ref_deg, generator_torque_ref)')
            predict = True
            pitch_ref, torque_ref = float(pitch_ref_deg), float(generator_torque_ref)
        if not _ekf_step(self._buf, y, pitch_ref, torque_ref, predict):
            raise ValueError(self.divergence_message())
        return float(x[1] + x[2])

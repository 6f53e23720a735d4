r"""Eight-state nonlinear model of the variable-speed wind turbine, eqs (18) and (22).

The model is

.. math::

    \dot x = f(x, v_w^r) + g u + T_{Fd}(x, t), \qquad y = h(x) = x_1,

with T_Fd = F_N(x) + d(t) the friction and disturbance term of eq. (26),
state ``x = [omega_r, omega_g, delta, xi, dxi/dt, theta, dtheta/dt, T_g]``
and input ``u = [theta_ref, T_g,ref]``.

Conventions (see ``docs/model.md`` for the reasons)
---------------------------------------------------
* The pitch state x6 is in **degrees** and x7 in deg/s.  The actuator eq. (17)
  is linear, so only the power coefficient eq. (3), whose fit is in degrees,
  sees the unit.
* The aerodynamics take the relative wind v_w^r = v_w - x5 of eq. (14).
* The aerodynamic torque is P_r / max(omega_r, guard) (eq. 1 is singular at
  omega_r = 0).
* Friction enters as torques divided by the inertias, as in eqs (18a) and
  (18b): F_N = [-F_r/J_r, -F_g/J_g, 0, 0, 0, 0, 0, 0].  Eq. (22) prints
  F_N = [-F_r, -F_g, 0, ...] without the inertias, which is not
  dimensionally an acceleration; eq. (18) is followed.
* The disturbance d(t) = A sin(w t) of the simulation section is added to the
  state derivatives with a gain per channel (all ones by default, as the paper
  writes d = [d1 ... d8]).

"""

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from vswt_common.state import NSTATES, STATE_NAMES, STATE_UNITS

from .aero import (
    MIN_RELATIVE_WIND,
    aerodynamic_power,
    aerodynamic_torque,
    power_coefficient,
    thrust_force,
    tip_speed_ratio,
)
from .friction import FrictionParameters, _friction_scalar, friction_torque

__all__ = ['holdable_wind_range', 'STATE_NAMES', 'STATE_UNITS', 'INPUT_NAMES', 'INPUT_UNITS',
           'NSTATES', 'NINPUTS', 'Uncertainty', 'TurbineModel', 'saturate_command']

#: Names of the inputs u1, u2 of eq. (22).
INPUT_NAMES = ('pitch_ref_deg', 'generator_torque_ref')
#: Units of the inputs.
INPUT_UNITS = ('deg', 'N m')
NINPUTS = 2


@dataclass(frozen=True)
class Uncertainty:
    """Friction and external disturbance T_Fd = F_N(x) + d(t), eq. (26).

    The default instance is the uncertainty of the paper's simulation
    section: the friction of eq. (19) with F_c = F_s = F_v = v_s = 0.001 and
    d(t) = 0.1 sin(0.5 t) on all eight channels.

    Attributes
    ----------
    friction : FrictionParameters or None
        Shaft friction of eq. (19); None for no friction.
    disturbance_amplitude : float
        A of d(t) = A sin(w t), in **state-derivative units** of each channel
        (rad/s^2 on omega_r, N m/s on T_g, ...).  On the rotor speed channel
        the paper's 0.1 rad/s^2 equals a torque of 0.1 J_r = 5.9e6 N m, larger
        than the rated rotor torque (3.9e6 N m): the disturbance dominates the
        rotor acceleration, while it is negligible on T_g.
    disturbance_frequency : float
        w [rad/s].
    disturbance_gains : tuple of 8 float
        Per-channel factor multiplying d(t) (which channels d enters).

    """

    friction: FrictionParameters = field(default_factory=FrictionParameters)
    disturbance_amplitude: float = 0.1
    disturbance_frequency: float = 0.5
    disturbance_gains: tuple = (1.0,) * NSTATES

    def __post_init__(self):
        if self.friction is not None and not isinstance(self.friction, FrictionParameters):
            raise ValueError('uncertainty.friction must be FrictionParameters or None')
        for name in ('disturbance_amplitude', 'disturbance_frequency'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f'uncertainty.{name} = {value!r} is invalid: '
                                 'must be a finite number')
            object.__setattr__(self, name, float(value))
        gains = tuple(float(g) for g in np.ravel(self.disturbance_gains))
        if len(gains) != NSTATES or not all(math.isfinite(g) for g in gains):
            raise ValueError('uncertainty.disturbance_gains must be 8 finite numbers, '
                             f'got {self.disturbance_gains!r}')
        object.__setattr__(self, 'disturbance_gains', gains)

    @classmethod
    def from_mapping(cls, mapping):
        """Build from a mapping.

        Keys: ``friction`` (a mapping for :class:`FrictionParameters`, or
        None/False for no friction), ``disturbance_amplitude``,
        ``disturbance_frequency``, ``disturbance_gains``.  Missing keys take
        the defaults; unknown keys raise ValueError.

        """
        known = ('friction', 'disturbance_amplitude', 'disturbance_frequency',
                 'disturbance_gains')
        unknown = sorted(str(k) for k in mapping if k not in known)
        if unknown:
            raise ValueError(f"unknown uncertainty parameter(s) {', '.join(unknown)}; "
                             f"known parameters are: {', '.join(known)}")
        kwargs = {k: v for k, v in mapping.items() if k != 'friction'}
        if 'friction' in mapping:
            fr = mapping['friction']
            kwargs['friction'] = (None if fr is None or fr is False
                                  else FrictionParameters.from_mapping(fr))
        return cls(**kwargs)

    def disturbance(self, t):
        """External disturbance d(t) [8-vector, state-derivative units]."""
        return (self.disturbance_amplitude * math.sin(self.disturbance_frequency * t)
                * np.asarray(self.disturbance_gains))


def saturate_command(u, params):
    """Clip an actuator demand to the actuator limits.

    Parameters
    ----------
    u : array_like, shape (2,)
        ``[theta_ref (deg), T_g,ref (N m)]``.
    params : TurbineParameters
        Supplies min_pitch_deg <= theta_ref <= max_pitch_deg and
        |T_g,ref| <= max_generator_torque.

    Returns
    -------
    u_saturated : ndarray, shape (2,)
    saturated : bool
        True if any component was clipped.

    Raises
    ------
    ValueError
        If `u` does not have two finite components.

    """
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (NINPUTS,) or not np.all(np.isfinite(u)):
        raise ValueError(f'command must be 2 finite numbers [pitch_ref_deg, '
                         f'generator_torque_ref], got {u.tolist()}')
    tmax = params.max_generator_torque
    sat = np.array([min(max(u[0], params.min_pitch_deg), params.max_pitch_deg),
                    min(max(u[1], -tmax), tmax)])
    return sat, bool(sat[0] != u[0] or sat[1] != u[1])


class TurbineModel:
    """The nonlinear turbine model of eq. (22) with the constants of the paper.

    Parameters
    ----------
    params : TurbineParameters

    Attributes
    ----------
    params : TurbineParameters
    A11, A12, A13, A21, A22, A23, A28, A32, A54, A55, A76, A77, A88 : float
        Constants of eq. (22), e.g. ``A11 = -D_s / J_r``,
        ``A23 = K_s / (J_g N_g)``, ``A77 = -2 zeta omega_n`` (printed
        -2 xi omega_n in eq. 22).
    g7, g8 : float
        Input gains ``omega_n^2`` and ``1 / tau_T``.

    Notes
    -----
    State and input units are :data:`STATE_UNITS` and :data:`INPUT_UNITS`.

    """

    def __init__(self, params):
        self.params = p = params
        Jr, Jg, Ng = p.rotor_inertia, p.generator_inertia, p.gear_ratio
        Ds, Ks = p.shaft_damping, p.shaft_stiffness
        self.A11 = -Ds / Jr
        self.A12 = Ds / (Jr * Ng)
        self.A13 = -Ks / Jr
        self.A21 = Ds / (Jg * Ng)
        self.A22 = -Ds / (Jg * Ng ** 2)
        self.A23 = Ks / (Jg * Ng)
        self.A28 = -1.0 / Jg
        self.A32 = -1.0 / Ng
        self.A54 = -p.tower_stiffness / p.tower_mass
        self.A55 = -p.tower_damping / p.tower_mass
        self.A76 = -p.pitch_natural_frequency ** 2
        self.A77 = -2.0 * p.pitch_damping_ratio * p.pitch_natural_frequency
        self.A88 = -1.0 / p.generator_time_constant
        self.g7 = p.pitch_natural_frequency ** 2
        self.g8 = 1.0 / p.generator_time_constant
        # 0.5 rho pi R^2, the factor of eqs (2) and (5)
        self._half_rho_area = 0.5 * p.air_density * math.pi * p.rotor_radius ** 2

    # ------------------------------------------------------------------
    # Matrices of eqs (22) and (26)
    # ------------------------------------------------------------------
    @property
    def state_matrix(self):
        """Constant linear part A of f (the matrix A of eq. 26), shape (8, 8).

        ``f(x, v) = A x + [fbar_1(x), 0, 0, 0, fbar_5(x), 0, 0, 0]``.

        """
        A = np.zeros((NSTATES, NSTATES))
        A[0, 0:3] = self.A11, self.A12, self.A13
        A[1, 0:3] = self.A21, self.A22, self.A23
        A[1, 7] = self.A28
        A[2, 0:2] = 1.0, self.A32
        A[3, 4] = 1.0
        A[4, 3:5] = self.A54, self.A55
        A[5, 6] = 1.0
        A[6, 5:7] = self.A76, self.A77
        A[7, 7] = self.A88
        return A

    @property
    def input_matrix(self):
        """Input matrix g of eq. (22), shape (8, 2): g[6, 0] = g7, g[7, 1] = g8."""
        g = np.zeros((NSTATES, NINPUTS))
        g[6, 0] = self.g7
        g[7, 1] = self.g8
        return g

    # ------------------------------------------------------------------
    # Dynamics
    # ------------------------------------------------------------------
    def _aero(self, x, wind_speed):
        """Relative wind, T_r and F_t for state(s) x (first axis = state)."""
        p = self.params
        vr = np.subtract(wind_speed, x[4])
        tr = aerodynamic_torque(x[0], vr, x[5], p.rotor_radius, p.air_density,
                                p.min_rotor_speed_for_aero)
        ft = tr / p.rotor_radius
        return vr, tr, ft

    def nominal_dynamics(self, x, wind_speed):
        """Nominal vector field f(x, v_w^r) of eq. (22).

        Includes the aerodynamic terms fbar_1 = P_r / (J_r omega_r) and
        fbar_5 = F_t / M_t, with v_w^r = `wind_speed` - x5 (eq. 14) and the
        rotor-speed guard of :func:`~vswt_plant.aero.aerodynamic_torque`.

        Parameters
        ----------
        x : array_like, shape (8,) or (8, N)
            State(s).
        wind_speed : float or array_like
            Free-stream wind v_w [m/s] (broadcast against ``x[0]``).

        Returns
        -------
        ndarray, same shape as `x`
            f(x, v) in state-derivative units.

        """
        x = np.asarray(x, dtype=float)
        _, tr, ft = self._aero(x, wind_speed)
        p = self.params
        rows = (tr / p.rotor_inertia + self.A11 * x[0] + self.A12 * x[1] + self.A13 * x[2],
                self.A21 * x[0] + self.A22 * x[1] + self.A23 * x[2] + self.A28 * x[7],
                x[0] + self.A32 * x[1],
                x[4],
                self.A54 * x[3] + self.A55 * x[4] + ft / p.tower_mass,
                x[6],
                self.A76 * x[5] + self.A77 * x[6],
                self.A88 * x[7])
        f = np.stack(np.broadcast_arrays(*rows)).astype(float)
        return f

    def friction_term(self, x, friction):
        """Friction part F_N(x) of T_Fd, as accelerations (eqs 18a, 18b).

        Returns ``[-F_r(omega_r)/J_r, -F_g(omega_g)/J_g, 0, 0, 0, 0, 0, 0]``
        (zeros if `friction` is None).

        """
        x = np.asarray(x, dtype=float)
        fn = np.zeros(x.shape)
        if friction is not None:
            fn[0] = -friction_torque(x[0], friction) / self.params.rotor_inertia
            fn[1] = -friction_torque(x[1], friction) / self.params.generator_inertia
        return fn

    def uncertainty_term(self, x, t, uncertainty):
        """Friction and disturbance T_Fd(x, t) = F_N(x) + d(t), eq. (26).

        Parameters
        ----------
        x : array_like, shape (8,)
        t : float
            Time [s] (d depends on it).
        uncertainty : Uncertainty or None

        Returns
        -------
        ndarray, shape (8,)
            Zeros if `uncertainty` is None.

        """
        x = np.asarray(x, dtype=float)
        if uncertainty is None:
            return np.zeros(x.shape)
        term = self.friction_term(x, uncertainty.friction)
        d = uncertainty.disturbance(t)
        return term + (d if x.ndim == 1 else d[:, None])

    def derivatives(self, t, x, u, wind_speed, uncertainty=None):
        """State derivative f(x, v) + g u + T_Fd(x, t) of eq. (22).

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (8,)
            State.
        u : array_like, shape (2,)
            ``[theta_ref (deg), T_g,ref (N m)]``, applied as given (saturate
            with :func:`saturate_command` first).
        wind_speed : float
            Free-stream wind v_w [m/s].
        uncertainty : Uncertainty, optional
            Friction and disturbance; None for the nominal model.

        Returns
        -------
        ndarray, shape (8,)

        """
        x = np.asarray(x, dtype=float)
        dx = self.nominal_dynamics(x, wind_speed)
        dx[6] += self.g7 * u[0]
        dx[7] += self.g8 * u[1]
        if uncertainty is not None:
            dx += self.uncertainty_term(x, t, uncertainty)
        return dx

    def outputs(self, x, wind_speed, uncertainty=None):
        """Return the derived quantities of a state.

        Parameters
        ----------
        x : array_like, shape (8,) or (8, N)
        wind_speed : float or array_like
            Free-stream wind v_w [m/s].
        uncertainty : Uncertainty, optional
            Only its friction is used (the friction torques are 0 without).

        Returns
        -------
        dict
            ``relative_wind_speed`` (v_w^r, eq. 14, m/s), ``tip_speed_ratio``
            (eq. 4), ``power_coefficient`` (eq. 3), ``aerodynamic_torque``
            (T_r, eq. 1, N m), ``aerodynamic_power`` (P_r, eq. 2, W),
            ``thrust_force`` (F_t, eq. 5, N), ``electrical_power``
            (P_e = T_g omega_g, eq. 16, W), ``rotor_friction_torque`` (F_r,
            eq. 19a, N m), ``generator_friction_torque`` (F_g, eq. 19b, N m).
            Floats for a single state, arrays otherwise.

        """
        p = self.params
        x = np.asarray(x, dtype=float)
        vr = np.subtract(wind_speed, x[4])
        friction = None if uncertainty is None else uncertainty.friction
        zero = np.zeros(np.shape(x[0]))
        out = {
            'relative_wind_speed': vr,
            'tip_speed_ratio': tip_speed_ratio(x[0], vr, p.rotor_radius),
            'power_coefficient': power_coefficient(
                tip_speed_ratio(x[0], vr, p.rotor_radius), x[5]),
            'aerodynamic_torque': aerodynamic_torque(
                x[0], vr, x[5], p.rotor_radius, p.air_density, p.min_rotor_speed_for_aero),
            'aerodynamic_power': aerodynamic_power(x[0], vr, x[5], p.rotor_radius,
                                                   p.air_density),
            'thrust_force': thrust_force(x[0], vr, x[5], p.rotor_radius, p.air_density,
                                         p.min_rotor_speed_for_aero),
            'electrical_power': x[7] * x[1],
            'rotor_friction_torque': (zero if friction is None
                                      else friction_torque(x[0], friction)),
            'generator_friction_torque': (zero if friction is None
                                          else friction_torque(x[1], friction)),
        }
        if x.ndim == 1:
            out = {k: float(v) for k, v in out.items()}
        return out

    # ------------------------------------------------------------------
    # Fast scalar path (used by the plant simulator)
    # ------------------------------------------------------------------
    def _scalar_rhs(self, uncertainty=None):
        """Return a pure-float closure ``rhs(t, x, u0, u1, v) -> list`` of 8 floats.

        Same equations as :meth:`derivatives`, written with :mod:`math` on
        python floats for speed in the fixed-step integrator.

        """
        p = self.params
        A11, A12, A13 = self.A11, self.A12, self.A13
        A21, A22, A23, A28 = self.A21, self.A22, self.A23, self.A28
        A32, A54, A55 = self.A32, self.A54, self.A55
        A76, A77, A88, g7, g8 = self.A76, self.A77, self.A88, self.g7, self.g8
        R = p.rotor_radius
        k_aero = self._half_rho_area
        inv_Jr, inv_Jg = 1.0 / p.rotor_inertia, 1.0 / p.generator_inertia
        inv_RMt = 1.0 / (R * p.tower_mass)
        guard = p.min_rotor_speed_for_aero
        min_wind = MIN_RELATIVE_WIND
        sin, pi = math.sin, math.pi
        if uncertainty is None:
            fric = None
            amp = 0.0
            freq = 0.0
            gains = (0.0,) * NSTATES
        else:
            fr = uncertainty.friction
            fric = None if fr is None else (fr.coulomb, fr.stiction, fr.viscous,
                                            fr.stiction_velocity)
            amp = uncertainty.disturbance_amplitude
            freq = uncertainty.disturbance_frequency
            gains = uncertainty.disturbance_gains
        G1, G2, G3, G4, G5, G6, G7, G8 = gains
        has_dist = amp != 0.0 and any(gains)

        def rhs(t, x, u0, u1, v):
            x1, x2, x3, x4, x5, x6, x7, x8 = x
            vr = v - x5
            if vr > min_wind:
                lam = x1 * R / vr
                dth = x6 - 2.0
                cp = ((0.5 - 0.0167 * dth) * sin(pi * (lam + 0.1) / (18.0 - 0.3 * dth))
                      - 0.00184 * (lam - 3.0) * dth)
                tr = k_aero * vr * vr * vr * cp / (x1 if x1 > guard else guard)
            else:
                tr = 0.0
            d1 = tr * inv_Jr + A11 * x1 + A12 * x2 + A13 * x3
            d2 = A21 * x1 + A22 * x2 + A23 * x3 + A28 * x8
            d5 = A54 * x4 + A55 * x5 + tr * inv_RMt
            d7 = A76 * x6 + A77 * x7 + g7 * u0
            d8 = A88 * x8 + g8 * u1
            d3 = x1 + A32 * x2
            d4 = x5
            d6 = x7
            if fric is not None:
                d1 -= _friction_scalar(x1, *fric) * inv_Jr
                d2 -= _friction_scalar(x2, *fric) * inv_Jg
            if has_dist:
                s = amp * sin(freq * t)
                return [d1 + G1 * s, d2 + G2 * s, d3 + G3 * s, d4 + G4 * s,
                        d5 + G5 * s, d6 + G6 * s, d7 + G7 * s, d8 + G8 * s]
            return [d1, d2, d3, d4, d5, d6, d7, d8]

        return rhs

    # ------------------------------------------------------------------
    # Linearisation and equilibria
    # ------------------------------------------------------------------
    def linearize(self, x0, u0, wind_speed, rel_step=6e-6):
        """Jacobians of the nominal model by central finite differences.

        Parameters
        ----------
        x0 : array_like, shape (8,)
            Operating state.
        u0 : array_like, shape (2,)
            Operating input.
        wind_speed : float
            Free-stream wind v_w [m/s], held fixed.
        rel_step : float, optional
            Step of component i is ``rel_step * max(|z_i|, 1)``; the default
            is about eps^(1/3), optimal for central differences.

        Returns
        -------
        A : ndarray, shape (8, 8)
            d(f + g u)/dx at (x0, u0).
        B : ndarray, shape (8, 2)
            d(f + g u)/du (equal to :attr:`input_matrix`).

        """
        x0 = np.asarray(x0, dtype=float)
        u0 = np.asarray(u0, dtype=float)

        def jac(fun, z0):
            cols = []
            for i in range(z0.size):
                h = rel_step * max(abs(z0[i]), 1.0)
                zp, zm = z0.copy(), z0.copy()
                zp[i] += h
                zm[i] -= h
                cols.append((fun(zp) - fun(zm)) / (2.0 * h))
            return np.column_stack(cols)

        A = jac(lambda x: self.derivatives(0.0, x, u0, wind_speed), x0)
        B = jac(lambda u: self.derivatives(0.0, x0, u, wind_speed), u0)
        return A, B

    def steady_state(self, wind_speed, pitch_deg=0.0, rotor_speed=None, friction=None):
        """Equilibrium of the model for a constant wind.

        With zero derivatives, eq. (18) gives in closed form: d(xi)/dt = 0 so
        v_w^r = v_w; delta-dot = 0 so omega_g = N_g omega_r; omega_r-dot = 0 so
        K_s delta = T_r - F_r; omega_g-dot = 0 so T_g = K_s delta / N_g - F_g;
        xi = F_t / K_t; theta = theta_ref, theta-dot = 0; T_g,ref = T_g.

        Parameters
        ----------
        wind_speed : float
            Constant free-stream wind v_w [m/s], > 0.
        pitch_deg : float or None, optional
            Pitch theta [deg].  None solves (with :func:`scipy.optimize.brentq`)
            for the pitch in [min_pitch_deg, max_pitch_deg] at which the
            generator torque equals the rated torque P_e,nom / omega_g,nom:
            the Region III operating point.
        rotor_speed : float, optional
            omega_r [rad/s]; default the optimal speed lambda_opt v_w / R
            (eq. 24) for a given pitch, the rated speed when `pitch_deg` is
            None.
        friction : FrictionParameters, optional
            Include the shaft friction of eq. (19) in the balance.

        Returns
        -------
        x : ndarray, shape (8,)
            Equilibrium state.
        u : ndarray, shape (2,)
            Input ``[theta, T_g]`` that holds it.

        Raises
        ------
        ValueError
            If `pitch_deg` is None and no pitch within the limits reaches the
            rated torque.

        """
        p = self.params
        v = float(wind_speed)
        if not v > 0.0:
            raise ValueError(f'wind_speed = {v} must be > 0 for an equilibrium')
        if rotor_speed is None:
            rotor_speed = (p.rated_rotor_speed if pitch_deg is None
                           else p.optimal_tip_speed_ratio * v / p.rotor_radius)
        wr = float(rotor_speed)
        wg = p.gear_ratio * wr
        fr = 0.0 if friction is None else float(friction_torque(wr, friction))
        fg = 0.0 if friction is None else float(friction_torque(wg, friction))

        def generator_torque(theta):
            tr = aerodynamic_torque(wr, v, theta, p.rotor_radius, p.air_density,
                                    p.min_rotor_speed_for_aero)
            return (tr - fr) / p.gear_ratio - fg, tr

        if pitch_deg is None:
            target = p.rated_generator_torque
            lo, hi = p.min_pitch_deg, p.max_pitch_deg
            glo, ghi = (generator_torque(th)[0] - target for th in (lo, hi))
            if glo * ghi > 0.0:
                raise ValueError(
                    f'no pitch in [{lo:g}, {hi:g}] deg gives the rated generator torque '
                    f'{target:.2f} N m at v_w = {v:g} m/s, omega_r = {wr:g} rad/s '
                    f'(torque at the limits: {glo + target:.1f}, {ghi + target:.1f} N m)')
            from scipy import optimize  # here: a plant node that never solves skips it
            pitch_deg = optimize.brentq(lambda th: generator_torque(th)[0] - target,
                                        lo, hi, xtol=1e-12, rtol=1e-14)
        theta = float(pitch_deg)
        tg, tr = generator_torque(theta)
        delta = (tr - fr) / p.shaft_stiffness
        xi = (tr / p.rotor_radius) / p.tower_stiffness
        x = np.array([wr, wg, delta, xi, 0.0, theta, 0.0, tg])
        return x, np.array([theta, tg])


@functools.lru_cache(maxsize=8)
def holdable_wind_range(turbine) -> tuple[float, float]:
    """Winds [m/s] in which the rated generator torque is reachable at the rated speed.

    At omega_r = omega_rated the steady generator torque T_r(v, theta)/N_g must equal the
    rated P_e,nom/omega_g,nom with theta within [min_pitch_deg, max_pitch_deg]. The lower
    bound is where theta = min pitch gives exactly the rated torque, the upper bound where
    theta = max pitch does (10.75 and 21.0 m/s for the paper's turbine). The result is a
    pure function of the (frozen, hashable) turbine parameters and is cached: it takes
    ~0.4 s and every Region III run and every scenario-set plan asks for it.

    Parameters
    ----------
    turbine : vswt_common.turbine.TurbineParameters
        The turbine (Table A1 and the actuator limits).

    Returns
    -------
    tuple of float
        ``(lowest, highest)`` wind speed [m/s]; NaN where no root lies in 1-60 m/s.
    """
    t = turbine
    w = t.rated_rotor_speed
    target = t.rated_generator_torque

    def excess(v, pitch):
        return float(aerodynamic_torque(w, v, pitch, t.rotor_radius, t.air_density,
                                        t.min_rotor_speed_for_aero)) / t.gear_ratio - target

    from scipy import optimize

    def root(pitch):
        grid = np.linspace(1.0, 60.0, 591)
        vals = [excess(v, pitch) for v in grid]
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if fa < 0.0 <= fb:
                return optimize.brentq(excess, a, b, args=(pitch,), xtol=1e-10)
        return math.nan

    return root(t.min_pitch_deg), root(t.max_pitch_deg)

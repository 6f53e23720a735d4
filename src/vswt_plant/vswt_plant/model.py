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

Kernels
-------
The per-step computations are compiled kernels (:func:`vswt_common.jit.kernel`) on
float64 arrays: :func:`plant_rhs` (eqs 18/22 with the friction of eq. 19 and d(t), the
right-hand side the plant integrates), :func:`plant_outputs` (what :meth:`TurbineModel.outputs`
gives for one state), :func:`uncertainty_term_into` (T_Fd of eq. 26 for one state) and
:func:`disturbance_into` (d(t)). They read the model's constants from one float64 array,
:meth:`TurbineModel.kernel_constants`, whose layout is given by the ``C_*`` indices below;
its first entries are :func:`~vswt_plant.aero.aero_constants`, so the same array serves
the aerodynamic kernels.

"""

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from vswt_common.jit import kernel
from vswt_common.state import NSTATES, STATE_NAMES, STATE_UNITS

from .aero import (
    AERO_CUBE,
    AERO_GUARD,
    AERO_HALF_RHO_AREA,
    AERO_RADIUS,
    AERO_SIZE,
    MIN_RELATIVE_WIND,
    aero_constants,
    aero_outputs,
    aerodynamic_power,
    aerodynamic_torque,
    power_coefficient,
    power_coefficient_scalar,
    thrust_force,
    tip_speed_ratio,
)
from .friction import (
    SQUARE_BY_POW,
    SQUARE_BY_PRODUCT,
    FrictionParameters,
    friction_torque,
    friction_torque_scalar,
)

__all__ = ['holdable_wind_range', 'STATE_NAMES', 'STATE_UNITS', 'INPUT_NAMES', 'INPUT_UNITS',
           'NSTATES', 'NINPUTS', 'Uncertainty', 'TurbineModel', 'saturate_command',
           'saturate_scalar',
           'plant_rhs', 'plant_outputs', 'uncertainty_term_into', 'disturbance_into',
           'OUTPUT_NAMES', 'NCONSTANTS']

#: Names of the inputs u1, u2 of eq. (22).
INPUT_NAMES = ('pitch_ref_deg', 'generator_torque_ref')
#: Units of the inputs.
INPUT_UNITS = ('deg', 'N m')
NINPUTS = 2

#: What :func:`plant_outputs` writes, in order (the keys of :meth:`TurbineModel.outputs`).
OUTPUT_NAMES = ('relative_wind_speed', 'tip_speed_ratio', 'power_coefficient',
                'aerodynamic_torque', 'aerodynamic_power', 'thrust_force', 'electrical_power',
                'rotor_friction_torque', 'generator_friction_torque')

# Layout of the constants array of the kernels (TurbineModel.kernel_constants). Indices
# 0-3 are those of vswt_plant.aero.aero_constants (R, 0.5 rho pi R^2, the eq. 1 guard, the
# exponent 3); then the constants of eq. (22), the inverses the right-hand side multiplies
# by, the actuator limits, and the uncertainty: flags (1.0 / 0.0) for "an uncertainty is
# given", "it has friction" and "d(t) enters the right-hand side" (A != 0 and some gain
# != 0), the friction of eq. (19) with the exponent 2 of its numpy scalar form (see
# vswt_plant.friction.SQUARE_BY_POW), A and w of d(t) = A sin(w t) and the 8 gains.
C_RADIUS, C_HALF_RHO_AREA, C_GUARD, C_CUBE = AERO_RADIUS, AERO_HALF_RHO_AREA, AERO_GUARD, \
    AERO_CUBE
(C_A11, C_A12, C_A13, C_A21, C_A22, C_A23, C_A28, C_A32, C_A54, C_A55, C_A76, C_A77, C_A88,
 C_G7, C_G8) = range(AERO_SIZE, AERO_SIZE + 15)
C_INV_JR, C_INV_JG, C_INV_RMT, C_JR, C_JG = range(AERO_SIZE + 15, AERO_SIZE + 20)
C_MIN_PITCH, C_MAX_PITCH, C_MAX_TORQUE = range(AERO_SIZE + 20, AERO_SIZE + 23)
(C_UNCERTAINTY, C_FRICTION, C_COULOMB, C_STICTION, C_VISCOUS, C_STICTION_VELOCITY,
 C_SQUARE, C_DISTURBANCE, C_AMPLITUDE, C_FREQUENCY) = range(AERO_SIZE + 23, AERO_SIZE + 33)
C_GAINS = AERO_SIZE + 33
#: Length of the constants array.
NCONSTANTS = C_GAINS + NSTATES


@kernel
def plant_rhs(t, x, u0, u1, wind_speed, c, out):
    """State derivative f(x, v_w^r) + g u + T_Fd(x, t) of eq. (22) into `out` (kernel).

    The right-hand side the plant integrates (:class:`~vswt_plant.integrate.PlantSimulator`):
    the nominal field with fbar_1 = P_r / (J_r omega_r) and fbar_5 = F_t / M_t, written
    with T_r = 0.5 rho pi R^2 (v_w^r)^3 C_p / max(omega_r, guard) (products, not ``pow``),
    the friction of eq. (19) (eqs 18a, 18b) and d(t) if `c` has them. Agrees with
    :meth:`TurbineModel.derivatives` to rounding (whose numpy form squares and cubes
    differently).

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (8,)
        State.
    u0, u1 : float
        theta_ref [deg] and T_g,ref [N m], applied as given.
    wind_speed : float
        Free-stream wind v_w [m/s].
    c : ndarray, shape (NCONSTANTS,)
        :meth:`TurbineModel.kernel_constants`.
    out : ndarray, shape (8,)
        Receives dx/dt (may not be `x`).

    """
    x1, x2, x3, x4, x5, x6, x7, x8 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    vr = wind_speed - x5                                                        # eq. (14)
    if vr > MIN_RELATIVE_WIND:
        guard = c[C_GUARD]
        cp = power_coefficient_scalar(x1 * c[C_RADIUS] / vr, x6)                # eqs (3), (4)
        tr = c[C_HALF_RHO_AREA] * vr * vr * vr * cp / (x1 if x1 > guard else guard)  # (1), (2)
    else:
        tr = 0.0
    d1 = tr * c[C_INV_JR] + c[C_A11] * x1 + c[C_A12] * x2 + c[C_A13] * x3       # (18a)
    d2 = c[C_A21] * x1 + c[C_A22] * x2 + c[C_A23] * x3 + c[C_A28] * x8          # (18b)
    d5 = c[C_A54] * x4 + c[C_A55] * x5 + tr * c[C_INV_RMT]                      # (18e), F_t = T_r/R
    d7 = c[C_A76] * x6 + c[C_A77] * x7 + c[C_G7] * u0                           # (17)
    d8 = c[C_A88] * x8 + c[C_G8] * u1                                           # (15)
    d3 = x1 + c[C_A32] * x2                                                     # (18c)
    d4 = x5
    d6 = x7
    if c[C_FRICTION] != 0.0:                                                    # eq. (19)
        fc, fs, fv, vs = c[C_COULOMB], c[C_STICTION], c[C_VISCOUS], c[C_STICTION_VELOCITY]
        d1 -= friction_torque_scalar(x1, fc, fs, fv, vs, SQUARE_BY_PRODUCT) * c[C_INV_JR]
        d2 -= friction_torque_scalar(x2, fc, fs, fv, vs, SQUARE_BY_PRODUCT) * c[C_INV_JG]
    if c[C_DISTURBANCE] != 0.0:                                                 # d(t)
        s = c[C_AMPLITUDE] * math.sin(c[C_FREQUENCY] * t)
        g = C_GAINS
        out[0] = d1 + c[g] * s
        out[1] = d2 + c[g + 1] * s
        out[2] = d3 + c[g + 2] * s
        out[3] = d4 + c[g + 3] * s
        out[4] = d5 + c[g + 4] * s
        out[5] = d6 + c[g + 5] * s
        out[6] = d7 + c[g + 6] * s
        out[7] = d8 + c[g + 7] * s
    else:
        out[0] = d1
        out[1] = d2
        out[2] = d3
        out[3] = d4
        out[4] = d5
        out[5] = d6
        out[6] = d7
        out[7] = d8


@kernel
def disturbance_into(t, amplitude, frequency, gains, out):
    """d(t) = A sin(w t) [gains] of the simulation section into `out` (kernel)."""
    s = amplitude * math.sin(frequency * t)
    for i in range(gains.size):
        out[i] = s * gains[i]


@kernel
def uncertainty_term_into(x, t, c, out):
    """T_Fd(x, t) = F_N(x) + d(t) of eq. (26) for one state into `out` (kernel).

    The bits of :meth:`TurbineModel.uncertainty_term` for an (8,) state: zeros without
    an uncertainty; F_N = [-F_r/J_r, -F_g/J_g, 0, ...] (eq. 19 in numpy's scalar form)
    plus d(t) otherwise.

    Parameters
    ----------
    x : ndarray, shape (8,)
    t : float
        Time [s].
    c : ndarray, shape (NCONSTANTS,)
        :meth:`TurbineModel.kernel_constants` of the uncertainty.
    out : ndarray, shape (8,)

    """
    if c[C_UNCERTAINTY] == 0.0:
        for i in range(NSTATES):
            out[i] = 0.0
        return
    f0 = 0.0
    f1 = 0.0
    if c[C_FRICTION] != 0.0:
        fc, fs, fv, vs, sq = (c[C_COULOMB], c[C_STICTION], c[C_VISCOUS],
                              c[C_STICTION_VELOCITY], c[C_SQUARE])
        f0 = -friction_torque_scalar(x[0], fc, fs, fv, vs, sq) / c[C_JR]
        f1 = -friction_torque_scalar(x[1], fc, fs, fv, vs, sq) / c[C_JG]
    s = c[C_AMPLITUDE] * math.sin(c[C_FREQUENCY] * t)
    out[0] = f0 + s * c[C_GAINS]
    out[1] = f1 + s * c[C_GAINS + 1]
    for i in range(2, NSTATES):
        out[i] = 0.0 + s * c[C_GAINS + i]


@kernel
def plant_outputs(x, wind_speed, c, out):
    """Write the derived quantities of one state into `out`, :data:`OUTPUT_NAMES` order (kernel).

    The bits of :meth:`TurbineModel.outputs` for an (8,) state: v_w^r (eq. 14), lambda
    (eq. 4), C_p (eq. 3), T_r (eq. 1), P_r (eq. 2), F_t (eq. 5), P_e = T_g omega_g
    (eq. 16) and the friction torques F_r, F_g (eq. 19; 0 without friction).

    Parameters
    ----------
    x : ndarray, shape (8,)
    wind_speed : float
        Free-stream wind v_w [m/s].
    c : ndarray, shape (NCONSTANTS,)
        :meth:`TurbineModel.kernel_constants` (its friction is used).
    out : ndarray, shape (9,)

    """
    aero_outputs(x[0], wind_speed, x[4], x[5], c, out)
    out[6] = x[7] * x[1]
    if c[C_FRICTION] != 0.0:
        fc, fs, fv, vs, sq = (c[C_COULOMB], c[C_STICTION], c[C_VISCOUS],
                              c[C_STICTION_VELOCITY], c[C_SQUARE])
        out[7] = friction_torque_scalar(x[0], fc, fs, fv, vs, sq)
        out[8] = friction_torque_scalar(x[1], fc, fs, fv, vs, sq)
    else:
        out[7] = 0.0
        out[8] = 0.0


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
        """External disturbance d(t) [8-vector, state-derivative units], by a kernel."""
        out = np.empty(NSTATES)
        disturbance_into(float(t), self.disturbance_amplitude, self.disturbance_frequency,
                         np.asarray(self.disturbance_gains, dtype=float), out)
        return out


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
    s0, s1, saturated = saturate_scalar(float(u[0]), float(u[1]), params)
    return np.array([s0, s1]), saturated


def saturate_scalar(pitch_ref_deg: float, generator_torque_ref: float, params):
    """Clip two finite floats to the actuator limits: ``(pitch, torque, saturated)``.

    The arithmetic of :func:`saturate_command` (which checks its input, then calls this),
    on floats and without arrays: the step loops of the plant and the observers use it.
    """
    tmax = params.max_generator_torque
    s0 = min(max(pitch_ref_deg, params.min_pitch_deg), params.max_pitch_deg)
    s1 = min(max(generator_torque_ref, -tmax), tmax)
    return s0, s1, (s0 != pitch_ref_deg or s1 != generator_torque_ref)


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
        self._constants = {}    # kernel_constants by uncertainty (frozen, hashable)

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
        if x.shape == (NSTATES,):
            out = np.empty(NSTATES)
            uncertainty_term_into(x, float(t), self._constants_of(uncertainty), out)
            return out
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
        if x.shape == (NSTATES,) and np.ndim(wind_speed) == 0:
            values = np.empty(len(OUTPUT_NAMES))
            plant_outputs(x, float(wind_speed), self._constants_of(uncertainty), values)
            return dict(zip(OUTPUT_NAMES, values.tolist(), strict=False))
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
    # Kernel constants and the scalar right-hand side
    # ------------------------------------------------------------------
    def kernel_constants(self, uncertainty=None):
        """Return the float64 constants array of the model's kernels.

        Parameters
        ----------
        uncertainty : Uncertainty, optional
            Friction and disturbance to include; None for the nominal model.

        Returns
        -------
        ndarray, shape (NCONSTANTS,)
            Laid out by the module's ``C_*`` indices; a new array on each call (built
            once per uncertainty and copied: callers may keep it).

        """
        return self._constants_of(uncertainty).copy()

    def _constants_of(self, uncertainty):
        """Return the model's own (cached, not to be modified) constants of `uncertainty`."""
        cached = self._constants.get(uncertainty)
        if cached is None:
            cached = self._constants[uncertainty] = self._build_constants(uncertainty)
        return cached

    def _build_constants(self, uncertainty):
        p = self.params
        c = np.zeros(NCONSTANTS)
        c[:AERO_SIZE] = aero_constants(p.rotor_radius, p.air_density,
                                       p.min_rotor_speed_for_aero)
        for index, name in ((C_A11, 'A11'), (C_A12, 'A12'), (C_A13, 'A13'), (C_A21, 'A21'),
                            (C_A22, 'A22'), (C_A23, 'A23'), (C_A28, 'A28'), (C_A32, 'A32'),
                            (C_A54, 'A54'), (C_A55, 'A55'), (C_A76, 'A76'), (C_A77, 'A77'),
                            (C_A88, 'A88'), (C_G7, 'g7'), (C_G8, 'g8')):
            c[index] = getattr(self, name)
        c[C_INV_JR] = 1.0 / p.rotor_inertia
        c[C_INV_JG] = 1.0 / p.generator_inertia
        c[C_INV_RMT] = 1.0 / (p.rotor_radius * p.tower_mass)
        c[C_JR] = p.rotor_inertia
        c[C_JG] = p.generator_inertia
        c[C_MIN_PITCH] = p.min_pitch_deg
        c[C_MAX_PITCH] = p.max_pitch_deg
        c[C_MAX_TORQUE] = p.max_generator_torque
        c[C_SQUARE] = SQUARE_BY_POW
        if uncertainty is not None:
            c[C_UNCERTAINTY] = 1.0
            fr = uncertainty.friction
            if fr is not None:
                c[C_FRICTION] = 1.0
                c[C_COULOMB], c[C_STICTION] = fr.coulomb, fr.stiction
                c[C_VISCOUS], c[C_STICTION_VELOCITY] = fr.viscous, fr.stiction_velocity
            gains = uncertainty.disturbance_gains
            c[C_AMPLITUDE] = uncertainty.disturbance_amplitude
            c[C_FREQUENCY] = uncertainty.disturbance_frequency
            c[C_GAINS:C_GAINS + NSTATES] = gains
            if uncertainty.disturbance_amplitude != 0.0 and any(gains):
                c[C_DISTURBANCE] = 1.0
        return c

    def _scalar_rhs(self, uncertainty=None):
        """Return a closure ``rhs(t, x, u0, u1, v) -> list`` of 8 floats.

        :func:`plant_rhs` on the constants of `uncertainty`, for callers that hold the
        state as a sequence of floats.

        """
        c = self.kernel_constants(uncertainty)
        out = np.empty(NSTATES)

        def rhs(t, x, u0, u1, v):
            plant_rhs(float(t), np.asarray(x, dtype=float), float(u0), float(u1), float(v),
                      c, out)
            return out.tolist()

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
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=False):
            if fa < 0.0 <= fb:
                return optimize.brentq(excess, a, b, args=(pitch,), xtol=1e-10)
        return math.nan

    return root(t.min_pitch_deg), root(t.max_pitch_deg)

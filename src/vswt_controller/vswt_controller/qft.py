r"""Quantitative-feedback-theory (QFT) comparators of eqs (86a) and (86b).

The paper prints two loop controllers as transfer functions of the rotor-speed error

.. math::

    \text{(86a), Region II:}\quad u_2 = T_{g,ref} =
        \frac{-9598 s^2 - 4.804\times10^5 s - 250.2}{s^2 + 1.468 s}\, e

    \text{(86b), Region III:}\quad u_1 = \theta_{ref} =
        \frac{-2.497\times10^5 s^2 - 2.971\times10^6 s - 7855}{s^2 + 1.118 s}\, e

and leaves open which error ``e`` they filter and in which unit (86b) gives the pitch.

Realisation and discretisation
------------------------------
:class:`LtiFilter` realises a proper transfer function with
:func:`scipy.signal.tf2ss`, brings it to modal (diagonal) form when its poles are real
and distinct (a similarity transform: the transfer function is unchanged), scales each
mode so that its input gain is 1, and discretises it at the control period with
:func:`scipy.signal.cont2discrete` (``'zoh'`` by default: the error is sampled and held
over the period, and the discrete filter is step invariant, i.e. its response to a
sampled step equals the continuous step response at the sampling instants; ``'bilinear'``
(Tustin) is available). Both QFT filters have one pole at 0 (an integrator) and one real
pole (a first-order lag), so in modal form they read

.. math::

    G(s) = D + \frac{r_0}{s} + \frac{r_1}{s + p},

(86a): D = -9598, r_0 = -170.44, r_1 = -4.6614e5, p = 1.468 (low-frequency gain of the
lag r_1/p = -3.175e5); (86b): D = -2.497e5, r_0 = -7026.0, r_1 = -2.6848e6, p = 1.118
(r_1/p = -2.401e6). The modal states are the integral of the error and the lagged error,
in rad and rad/s.

Anti-windup
-----------
Every command is clipped to the actuator limits (``lower``, ``upper``). With
``anti_windup='clamp'`` (conditional integration) the integrator modes (continuous pole
at 0) are not updated in a step whose unclipped output lies beyond a limit when the
update would push it further beyond; stable modes always evolve. This is the textbook
clamping scheme of a PI controller applied to the filter's integrator only. With
``'none'`` the filter runs linearly and only its output is clipped.

Sign convention of the error
----------------------------
Both filters have negative gains. With ``e = omega_ref - omega_r`` (``error =
'reference_minus_measured'``, the usual u = G(s)(r - y) of loop shaping) an overspeed
raises the generator torque in Region II and the pitch in Region III, both of which slow
the rotor: negative feedback. With the paper's other error convention ``e = omega_r -
omega_ref`` (eqs 59, 85, Figs 21-22: ``'measured_minus_reference'``) the same gains give
positive feedback. ``docs/controllers_linear.md`` has the measured evidence.

"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.jit import kernel
from vswt_common.parameters import check_fields, param

from ._blas import dot, gemv

__all__ = ['LtiFilter', 'QftParameters', 'QftController', 'transfer_function_problem',
           'REGION2_NUMERATOR', 'REGION2_DENOMINATOR', 'REGION3_NUMERATOR', 'REGION3_DENOMINATOR',
           'ERROR_CONVENTIONS', 'ERROR_SIDES', 'PITCH_UNITS', 'speed_error']

#: Eq. (86a): T_g,ref(s) / e(s), Region II [N m per rad/s].
REGION2_NUMERATOR = (-9598.0, -4.804e5, -250.2)
REGION2_DENOMINATOR = (1.0, 1.468, 0.0)
#: Eq. (86b): theta_ref(s) / e(s), Region III [pitch unit per rad/s].
REGION3_NUMERATOR = (-2.497e5, -2.971e6, -7855.0)
REGION3_DENOMINATOR = (1.0, 1.118, 0.0)

#: Which speed error the linear comparators filter.
ERROR_CONVENTIONS = ('measured_minus_reference', 'reference_minus_measured')
#: Which side of the gearbox the speed error is expressed on: ``'rotor'`` is omega_r -
#: omega_ref itself, ``'generator'`` the same error referred to the generator shaft,
#: N_g (omega_r - omega_ref) (what a generator-speed loop sees in steady state).
ERROR_SIDES = ('rotor', 'generator')
#: Unit the linear comparators' pitch output is read in.
PITCH_UNITS = ('deg', 'rad')
DISCRETIZATIONS = ('zoh', 'bilinear')
ANTI_WINDUP = ('clamp', 'none')


def speed_error(rotor_speed, reference, convention, side='rotor', gear_ratio=1.0):
    """Return the speed error a linear comparator filters [rad/s].

    Parameters
    ----------
    rotor_speed : float
        Measured omega_r [rad/s].
    reference : float
        omega_ref [rad/s] (omega_r,opt of eq. 24 or the rated speed).
    convention : {'measured_minus_reference', 'reference_minus_measured'}
        ``e = omega_r - omega_ref`` (as printed with eq. 85) or
        ``e = omega_ref - omega_r``.
    side : {'rotor', 'generator'}, optional
        ``'generator'`` multiplies the error by `gear_ratio` (the error of the
        generator-shaft speed N_g omega_r against N_g omega_ref).
    gear_ratio : float, optional
        N_g, used with ``side='generator'``.

    Returns
    -------
    float

    """
    if convention == 'measured_minus_reference':
        e = float(rotor_speed) - float(reference)
    elif convention == 'reference_minus_measured':
        e = float(reference) - float(rotor_speed)
    else:
        raise ValueError(f'error convention {convention!r} is invalid: must be one of '
                         f'{", ".join(ERROR_CONVENTIONS)}')
    if side == 'rotor':
        return e
    if side == 'generator':
        return float(gear_ratio) * e
    raise ValueError(f'error side {side!r} is invalid: must be one of {", ".join(ERROR_SIDES)}')


def transfer_function_problem(numerator, denominator) -> str | None:
    """Return why ``numerator / denominator`` is no proper transfer function, or None.

    The coefficients are in descending powers of s, leading zeros ignored. The reason ends
    with the fix: a zero denominator, a numerator of higher degree than the denominator
    (not proper: no state-space realisation), or coefficients that overflow when divided
    by the leading coefficient of the denominator.
    """
    num = np.atleast_1d(np.asarray(numerator, dtype=float))
    den = np.atleast_1d(np.asarray(denominator, dtype=float))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        return 'the coefficients must be finite; give finite numbers'
    den = np.trim_zeros(den, 'f')
    num = np.trim_zeros(num, 'f') if np.any(num) else np.zeros(1)
    if den.size == 0:
        return 'the denominator is zero; give a polynomial with a non-zero coefficient'
    if num.size > den.size:
        return (f'the transfer function must be proper: numerator degree {num.size - 1} > '
                f'denominator degree {den.size - 1}; give a numerator of degree <= '
                f'{den.size - 1} or a denominator of degree >= {num.size - 1} (descending '
                f'powers of s)')
    with np.errstate(all='ignore'):
        scaled = np.concatenate([num, den]) / den[0]
    if not np.all(np.isfinite(scaled)):
        return (f'the coefficients divided by the leading one of the denominator '
                f'({den[0]:g}) overflow; scale them to a common range')
    return None


def _modal_form(A, B, C, rtol=1e-9):
    """Diagonalise (A, B, C) when A has real distinct eigenvalues.

    Each mode is scaled to unit input gain. Returns ``(A, B, C, modal)``; when A is not
    diagonalisable with real eigenvalues the input is returned unchanged with
    ``modal=False``.
    """
    n = A.shape[0]
    if n == 0:
        return A, B, C, False
    eigvals, V = np.linalg.eig(A)
    if np.any(np.abs(eigvals.imag) > 0.0):
        return A, B, C, False
    eigvals = eigvals.real
    V = V.real
    scale = max(1.0, float(np.max(np.abs(eigvals))))
    gaps = np.abs(eigvals[:, None] - eigvals[None, :]) + np.eye(n) * scale
    if np.min(gaps) <= rtol * scale or np.linalg.cond(V) > 1e8:
        return A, B, C, False
    b = np.linalg.solve(V, B).reshape(-1)
    if np.any(np.abs(b) <= rtol * np.max(np.abs(b))):
        return A, B, C, False        # an uncontrollable mode: keep the canonical form
    T = V * b                          # columns scaled so that T^-1 B = 1
    Tinv = np.linalg.inv(T)
    Am = Tinv @ A @ T
    Am = np.diag(np.diag(Am))          # exactly diagonal (rounding off the off-diagonals)
    return Am, Tinv @ B, C @ T, True


@kernel
def lti_step(e, Ad, Bd, Cd, Dd, lower, upper, clamp, modes, state, new, scratch, out):
    """One sample of the discrete filter, in place: ``state`` advanced, ``out`` filled.

    ``u = C x + D e`` (numpy's dot), ``u_sat = min(max(u, lower), upper)``, ``x+ = A x +
    B e`` (numpy's matrix-vector product); with ``clamp`` the integrator modes (indices
    ``modes``) keep their value when ``(C_I (x+_I - x_I)) (u - u_sat) > 0``.
    ``out = [u_sat, u]``; ``new`` and ``scratch`` (size >= 2 len(modes)) are scratch.
    """
    n = state.shape[0]
    u = dot(Cd, state) + Dd * e
    u_sat = lower if lower > u else u              # Python's min(max(u, lower), upper)
    u_sat = upper if upper < u_sat else u_sat
    if n > 0:
        gemv(Ad, state, new)
        for i in range(n):
            new[i] = new[i] + Bd[i] * e
    m = modes.shape[0]
    if clamp and u_sat != u and m > 0:
        c = scratch[0:m]
        step = scratch[m:2 * m]
        for k in range(m):
            c[k] = Cd[modes[k]]
            step[k] = new[modes[k]] - state[modes[k]]
        if dot(c, step) * (u - u_sat) > 0.0:      # the integrator would wind further out
            for k in range(m):
                new[modes[k]] = state[modes[k]]
    for i in range(n):
        state[i] = new[i]
    out[0] = u_sat
    out[1] = u


class LtiFilter:
    """A proper SISO transfer function, discretised, with saturated output.

    Parameters
    ----------
    numerator, denominator : sequence of float
        Coefficients in descending powers of s, ``len(numerator) <= len(denominator)``.
    period : float
        Sampling (control) period T [s], > 0.
    method : {'zoh', 'bilinear'}, optional
        :func:`scipy.signal.cont2discrete` method.
    lower, upper : float, optional
        Output limits (``-inf``/``inf`` for none).
    anti_windup : {'clamp', 'none'}, optional
        Conditional integration of the integrator modes (see the module notes).

    Attributes
    ----------
    continuous : tuple of ndarray
        (A, B, C, D) of the continuous realisation (modal when possible).
    discrete : tuple of ndarray
        (Ad, Bd, Cd, Dd) at `period`.
    integrator_modes : ndarray of bool
        States whose continuous pole is 0 (held by the anti-windup).
    state : ndarray
        Current state.

    """

    def __init__(self, numerator, denominator, period, method='zoh', lower=-math.inf,
                 upper=math.inf, anti_windup='clamp'):
        problem = transfer_function_problem(numerator, denominator)
        if problem:
            raise ValueError(problem)
        num = np.atleast_1d(np.asarray(numerator, dtype=float))
        den = np.trim_zeros(np.atleast_1d(np.asarray(denominator, dtype=float)), 'f')
        num = np.trim_zeros(num, 'f') if np.any(num) else np.zeros(1)
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0 [s]')
        if method not in DISCRETIZATIONS:
            raise ValueError(f'method {method!r} is invalid: must be one of '
                             f'{", ".join(DISCRETIZATIONS)}')
        if anti_windup not in ANTI_WINDUP:
            raise ValueError(f'anti_windup {anti_windup!r} is invalid: must be one of '
                             f'{", ".join(ANTI_WINDUP)}')
        if not lower <= upper:
            raise ValueError(f'lower = {lower} must be <= upper = {upper}')
        self.numerator, self.denominator = num, den
        self.period = float(period)
        self.method = method
        self.lower, self.upper = float(lower), float(upper)
        self.anti_windup = anti_windup
        from scipy import signal  # here: importing it costs a node 1.5 s at start-up
        with np.errstate(all='ignore'):
            A, B, C, D = signal.tf2ss(num, den)
        if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
            raise ValueError('the state-space realisation overflows (coefficients of too '
                             'different magnitudes); scale them to a common range')
        A, B, C, self.modal = _modal_form(A, B, C)
        self.continuous = (A, B, C, D)
        with np.errstate(all='ignore'):
            Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), self.period,
                                                     method=method)
        if not all(np.all(np.isfinite(m)) for m in (Ad, Bd, Cd, Dd)):
            raise ValueError(f'the filter discretised at the period {self.period:g} s is '
                             f'not finite (its poles are too fast for the period); give '
                             f'slower poles or a shorter period')
        self.discrete = (Ad, Bd.reshape(-1), Cd.reshape(-1), float(Dd.reshape(-1)[0]))
        poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
        scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
        if self.modal:
            self.integrator_modes = np.abs(np.diag(A)) <= 1e-12 * scale
        else:   # canonical form: every state carries the integrator, hold them all
            self.integrator_modes = np.full(A.shape[0],
                                            bool(np.any(np.abs(poles) <= 1e-12 * scale)))
        self.state = np.zeros(A.shape[0])
        self.last_unsaturated = 0.0
        self.saturated = False
        self._modes = np.flatnonzero(self.integrator_modes).astype(np.int64)
        self._new = np.zeros(A.shape[0])
        self._scratch = np.zeros(2 * self._modes.size)
        self._out = np.zeros(2)

    # ------------------------------------------------------------------
    def reset(self, state=None):
        """Zero the state (or set it)."""
        self.state = np.zeros_like(self.state) if state is None else \
            np.asarray(state, dtype=float).reshape(self.state.shape).copy()

    def kernel_arguments(self) -> tuple:
        """Return the arguments of :func:`lti_step` after ``e``: the filter's own arrays.

        ``(Ad, Bd, Cd, Dd, lower, upper, clamp, modes, state, new, scratch, out)``; the state
        is advanced in place (made a contiguous float64 array first, as :meth:`step` does).
        """
        if self.state.dtype != np.float64 or not self.state.flags.c_contiguous:
            self.state = np.ascontiguousarray(self.state, dtype=float)
        Ad, Bd, Cd, Dd = self.discrete
        return (Ad, Bd, Cd, Dd, self.lower, self.upper, self.anti_windup == 'clamp',
                self._modes, self.state, self._new, self._scratch, self._out)

    def output(self, error):
        """Unsaturated output ``C x + D e`` for the current state (no update)."""
        _, _, Cd, Dd = self.discrete
        return float(Cd @ self.state + Dd * float(error))

    def step(self, error):
        """One sample: return the saturated output and advance the state.

        Parameters
        ----------
        error : float
            Filter input e_k (held over the period for ``'zoh'``).

        Returns
        -------
        float
            ``clip(C x_k + D e_k, lower, upper)``.

        """
        e = float(error)
        if not math.isfinite(e):
            raise ValueError(f'filter input {error!r} must be finite')
        Ad, Bd, Cd, Dd = self.discrete
        if self.state.dtype != np.float64 or not self.state.flags.c_contiguous:
            self.state = np.ascontiguousarray(self.state, dtype=float)
        out = self._out
        lti_step(e, Ad, Bd, Cd, Dd, self.lower, self.upper, self.anti_windup == 'clamp',
                 self._modes, self.state, self._new, self._scratch, out)
        u, u_sat = float(out[1]), float(out[0])
        self.last_unsaturated = u
        self.saturated = u_sat != u
        return u_sat

    # ------------------------------------------------------------------
    def frequency_response(self, omega, discrete=True):
        """Complex response at angular frequencies ``omega`` [rad/s] (linear, no limits).

        ``discrete=True`` evaluates the discretised filter at ``z = exp(j omega T)``;
        ``False`` the continuous realisation at ``s = j omega``.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if discrete:
            Ad, Bd, Cd, Dd = self.discrete
            z = np.exp(1j * omega * self.period)
            mats = [(zz * np.eye(Ad.shape[0]) - Ad) for zz in z]
            return np.array([Cd @ np.linalg.solve(m, Bd) + Dd for m in mats])
        A, B, C, D = self.continuous
        B = B.reshape(-1)
        C = C.reshape(-1)
        return np.array([C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B)
                         + float(D.reshape(-1)[0]) for w in omega])


@dataclass(frozen=True)
class QftParameters:
    """Settings of the QFT comparators, eqs (86a) and (86b).

    Each field is a ROS parameter of the ``qft`` node (``region2_numerator`` is
    ``region2.numerator``, ...); its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition). The filter's
    ``anti_windup`` is described at :class:`LtiFilter`.
    """

    region2_numerator: tuple = param(
        REGION2_NUMERATOR, 'numerator of eq. (86a), descending powers of s (T_g,ref per '
        'rad/s of error)', unit='N m per rad/s', name='region2.numerator')
    region2_denominator: tuple = param(
        REGION2_DENOMINATOR, 'denominator of eq. (86a), descending powers of s',
        name='region2.denominator')
    region3_numerator: tuple = param(
        REGION3_NUMERATOR, 'numerator of eq. (86b), descending powers of s (theta_ref per '
        'rad/s of error)', unit='pitch_units per rad/s', name='region3.numerator')
    region3_denominator: tuple = param(
        REGION3_DENOMINATOR, 'denominator of eq. (86b), descending powers of s',
        name='region3.denominator')
    error: str = param(
        'measured_minus_reference', 'filtered error: "measured_minus_reference" = omega_r - '
        'omega_ref (the paper\'s convention of eqs 59, 85), "reference_minus_measured" = '
        'omega_ref - omega_r', choices=ERROR_CONVENTIONS)
    error_side: str = param(
        'rotor', 'shaft the speed error is taken on: "rotor" or "generator" (N_g times the '
        'rotor error)', choices=ERROR_SIDES)
    pitch_units: str = param(
        'deg', 'unit of the (86b) output (the command is sent in degrees)',
        choices=PITCH_UNITS)
    discretization: str = param(
        'zoh', 'scipy.signal.cont2discrete method at the control period',
        choices=DISCRETIZATIONS)
    anti_windup: str = param(
        'clamp', 'integrator mode at the actuator limits: "clamp" (conditional '
        'integration) or "none"', choices=ANTI_WINDUP)

    def __post_init__(self):
        check_fields(self, 'qft')
        for f in ('region2_numerator', 'region2_denominator', 'region3_numerator',
                  'region3_denominator'):
            if not getattr(self, f):
                raise ConfigError(f'qft: {f.replace("_", ".")} = () is invalid: give the '
                                  f'polynomial\'s coefficients, descending powers of s')
        for region in ('region2', 'region3'):
            num = getattr(self, f'{region}_numerator')
            den = getattr(self, f'{region}_denominator')
            problem = transfer_function_problem(num, den)
            if problem:
                raise ConfigError(f'qft: {region}.numerator = {list(num)!r} over '
                                  f'{region}.denominator = {list(den)!r} is invalid: '
                                  f'{problem}')

    @classmethod
    def from_mapping(cls, mapping):
        """Build from node parameters (dotted ``region2.numerator`` names accepted)."""
        known = {f.name for f in fields(cls)}
        kwargs = {}
        for key, value in mapping.items():
            name = key.replace('.', '_')
            if name not in known:
                raise ValueError(f'unknown qft parameter {key!r}; known: '
                                 f'{", ".join(sorted(known))}')
            kwargs[name] = value
        return cls(**kwargs)


class QftController:
    """QFT law of one region as a sampled controller.

    Region II: T_g,ref = clip(G_86a(z) e, -T_max, T_max), theta_ref = min pitch, the
    reference is omega_r,opt = lambda_opt v_w / R (eq. 24) from the wind measurement.
    Region III: theta_ref = clip(G_86b(z) e) in degrees, T_g,ref = P_e,nom/omega_g,nom
    (40680.17 N m), reference the rated rotor speed.

    Parameters
    ----------
    params : TurbineParameters
    region : {2, 3}
    period : float
        Control period [s].
    qft : QftParameters, optional

    """

    def __init__(self, params, region, period, qft=None):
        self.params = params
        self.qft = QftParameters() if qft is None else qft
        if region not in (2, 3):
            raise ValueError(f'region = {region!r} is invalid: must be 2 or 3')
        self.region = int(region)
        q = self.qft
        if self.region == 2:
            num, den = q.region2_numerator, q.region2_denominator
            self.scale = 1.0
            lower, upper = -params.max_generator_torque, params.max_generator_torque
        else:
            num, den = q.region3_numerator, q.region3_denominator
            self.scale = 180.0 / math.pi if q.pitch_units == 'rad' else 1.0
            lower, upper = params.min_pitch_deg / self.scale, params.max_pitch_deg / self.scale
        try:
            self.filter = LtiFilter(num, den, period, method=q.discretization, lower=lower,
                                    upper=upper, anti_windup=q.anti_windup)
        except ValueError as exc:
            raise ConfigError(f'qft: region{self.region}.numerator = {list(num)!r} over '
                              f'region{self.region}.denominator = {list(den)!r}: '
                              f'{exc}') from None

    def reference(self, wind_speed):
        """omega_ref [rad/s]: eq. (24) in Region II, the rated speed in Region III."""
        p = self.params
        if self.region == 2:
            return p.optimal_tip_speed_ratio * float(wind_speed) / p.rotor_radius
        return float(p.rated_rotor_speed)

    def error(self, rotor_speed, wind_speed=None):
        """Return the filter input e [rad/s] for a measured rotor speed (and wind in Region II)."""
        return speed_error(rotor_speed, self.reference(wind_speed), self.qft.error,
                           self.qft.error_side, self.params.gear_ratio)

    def step(self, rotor_speed, wind_speed=None):
        """Command ``(theta_ref [deg], T_g,ref [N m])`` of one control period.

        Parameters
        ----------
        rotor_speed : float
            Measured omega_r [rad/s].
        wind_speed : float, optional
            Measured v_w [m/s]; required in Region II.

        """
        p = self.params
        if self.region == 2:
            if wind_speed is None:
                raise ValueError('QFT in Region II needs the wind speed (eq. 24 reference)')
            e = self.error(rotor_speed, wind_speed)
            return float(p.min_pitch_deg), self.filter.step(e)
        e = self.error(rotor_speed)
        return self.filter.step(e) * self.scale, float(p.rated_generator_torque)

    def __call__(self, t, x, wind_speed=None):
        """``controller(t, x) -> u`` for :func:`vswt_plant.integrate.simulate` (uses x[0])."""
        return np.array(self.step(x[0], wind_speed))

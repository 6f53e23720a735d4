"""Aerodynamics of the rotor, eqs (1)-(6) with the relative wind of eq. (14).

All functions are vectorised: their arguments may be floats or numpy arrays
that broadcast together.  Scalars in give numpy scalars (or 0-d results) out.

Which wind enters
-----------------
Eqs (2) and (5) are written with the free-stream wind v_w, but eq. (4) defines
lambda with the relative wind v_w^r = v_w - d(xi)/dt of eq. (14), and the state
equations (18a), (18e) and the function fbar_1(x) = P_r(omega_r, theta, v_w^r) /
(J_r omega_r) of eq. (22) use P_r and F_t as functions of v_w^r.  This module
therefore takes the *relative* wind speed everywhere; the caller computes it
from the tower velocity (see :func:`relative_wind_speed`).

Pitch unit
----------
The power coefficient of eq. (3) is an empirical fit whose pitch argument is
in **degrees** (its pitch offsets "theta - 2" and its 0-25 deg operating range
only make sense in degrees).  Every pitch argument here is in degrees.

Non-positive inflow
-------------------
Eq. (3) is a fit for positive inflow.  For v_w^r <= 0 (the tower moving
downwind faster than the wind) the power and thrust are set to zero; both
tend to zero continuously as v_w^r -> 0+, since P_r ~ (v_w^r)^3 Cp.

Kernels
-------
Eq. (3) is written once, in :func:`power_coefficient_scalar` (with its lambda-slope in
:func:`power_coefficient_and_slope_scalar`); everything else here is built on it. The
``*_scalar`` functions and :func:`aero_outputs` are compiled kernels
(:func:`vswt_common.jit.kernel`) for the per-step code of the plant, its node and the
observers; the vectorised functions run the same kernels element by element, so that a
state's C_p, T_r, P_r and F_t have the same bits whichever way they are asked for.
The kernels that need the rotor's constants take them as one float64 array, built once by
:func:`aero_constants`.

"""

import math

import numpy as np

from vswt_common.jit import kernel

__all__ = ['relative_wind_speed', 'tip_speed_ratio', 'power_coefficient',
           'thrust_coefficient', 'aerodynamic_power', 'aerodynamic_torque',
           'thrust_force', 'optimal_power_coefficient', 'MIN_RELATIVE_WIND',
           'power_coefficient_scalar', 'power_coefficient_and_slope_scalar',
           'tip_speed_ratio_scalar', 'aerodynamic_power_scalar', 'aerodynamic_torque_scalar',
           'aero_outputs', 'aero_constants', 'AERO_OUTPUTS', 'AERO_RADIUS',
           'AERO_HALF_RHO_AREA', 'AERO_GUARD', 'AERO_CUBE', 'AERO_SIZE']


#: Relative wind [m/s] below which the rotor is taken to be in still air (no aerodynamic
#: power or thrust, lambda infinite). Without it a vanishing positive v_w^r (e.g. 1e-308)
#: overflows lambda = omega_r R / v_w^r to inf and eq. (3) to NaN; the power such a wind
#: carries (P_r ~ omega_r R v^2) is far below anything the model resolves.
MIN_RELATIVE_WIND = 1.0e-3

#: Layout of the constants array of the kernels (see :func:`aero_constants`): R [m],
#: 0.5 rho pi R^2 [kg/m] (the factor of eqs 2 and 5), the rotor-speed guard of eq. (1)
#: [rad/s], and the exponent 3 of (v_w^r)^3 in eq. (2), kept as data so that the compiled
#: code calls libm ``pow`` at run time as numpy does (not a product of three factors).
AERO_RADIUS, AERO_HALF_RHO_AREA, AERO_GUARD, AERO_CUBE = 0, 1, 2, 3
AERO_SIZE = 4

#: What :func:`aero_outputs` writes, in order (units: m/s, -, -, N m, W, N).
AERO_OUTPUTS = ('relative_wind_speed', 'tip_speed_ratio', 'power_coefficient',
                'aerodynamic_torque', 'aerodynamic_power', 'thrust_force')


def aero_constants(rotor_radius, air_density, min_rotor_speed=0.01):
    """Return the constants array of the aerodynamic kernels.

    Parameters
    ----------
    rotor_radius : float
        R [m].
    air_density : float
        rho [kg/m^3].
    min_rotor_speed : float, optional
        Rotor-speed guard of eq. (1) [rad/s]
        (``TurbineParameters.min_rotor_speed_for_aero``).

    Returns
    -------
    ndarray, shape (AERO_SIZE,)
        Indexed by ``AERO_RADIUS``, ``AERO_HALF_RHO_AREA``, ``AERO_GUARD``, ``AERO_CUBE``.

    """
    c = np.empty(AERO_SIZE)
    c[AERO_RADIUS] = rotor_radius
    c[AERO_HALF_RHO_AREA] = 0.5 * air_density * math.pi * rotor_radius ** 2
    c[AERO_GUARD] = min_rotor_speed
    c[AERO_CUBE] = 3.0
    return c


# ----------------------------------------------------------------------------------
# Scalar kernels (numpy's error model: a division by zero gives inf/NaN, as the numpy
# expressions they replace did, not ZeroDivisionError)
# ----------------------------------------------------------------------------------
@kernel(error_model='numpy')
def _equation_3_terms(tip_speed_ratio, pitch_deg):
    """Pieces of eq. (3): theta - 2, amplitude a, period b and the sine's argument.

    C_p = a sin(pi (lambda + 0.1) / b) - 0.00184 (lambda - 3)(theta - 2) with
    a = 0.5 - 0.0167 (theta - 2) and b = 18 - 0.3 (theta - 2).
    """
    dth = pitch_deg - 2.0
    amplitude = 0.5 - 0.0167 * dth
    period = 18.0 - 0.3 * dth
    return dth, amplitude, period, math.pi * (tip_speed_ratio + 0.1) / period


@kernel(error_model='numpy')
def power_coefficient_scalar(tip_speed_ratio, pitch_deg):
    """Power coefficient C_p(lambda, theta) of eq. (3) for one operating point (kernel).

    Parameters
    ----------
    tip_speed_ratio : float
        lambda [-].
    pitch_deg : float
        theta [deg].

    Returns
    -------
    float
        C_p [-] (NaN for an infinite lambda).

    """
    dth, amplitude, _, argument = _equation_3_terms(tip_speed_ratio, pitch_deg)
    if math.isinf(argument):    # still air (lambda infinite): sin is NaN; CPython's raises
        return math.nan
    return amplitude * math.sin(argument) - 0.00184 * (tip_speed_ratio - 3.0) * dth


@kernel(error_model='numpy')
def power_coefficient_and_slope_scalar(tip_speed_ratio, pitch_deg):
    """C_p(lambda, theta) of eq. (3) and its partial dC_p/dlambda (kernel).

    Parameters
    ----------
    tip_speed_ratio : float
        lambda [-].
    pitch_deg : float
        theta [deg].

    Returns
    -------
    cp, dcp_dlambda : float
        C_p [-] (the bits of :func:`power_coefficient_scalar`) and
        a cos(pi (lambda + 0.1) / b) pi / b - 0.00184 (theta - 2) [-].

    """
    dth, amplitude, period, argument = _equation_3_terms(tip_speed_ratio, pitch_deg)
    slope = amplitude * math.cos(argument) * math.pi / period - 0.00184 * dth
    return power_coefficient_scalar(tip_speed_ratio, pitch_deg), slope


@kernel(error_model='numpy')
def tip_speed_ratio_scalar(rotor_speed, relative_wind_speed, rotor_radius):
    """Tip speed ratio lambda = omega_r R / v_w^r of eq. (4) (kernel).

    Returns ``inf`` signed like omega_r (NaN for omega_r = 0) where
    v_w^r <= MIN_RELATIVE_WIND, as :func:`tip_speed_ratio`.
    """
    if relative_wind_speed > MIN_RELATIVE_WIND:
        return rotor_speed * rotor_radius / relative_wind_speed
    if rotor_speed > 0.0:
        return math.inf
    if rotor_speed < 0.0:
        return -math.inf
    return math.nan


@kernel(error_model='numpy')
def aerodynamic_power_scalar(rotor_speed, relative_wind_speed, pitch_deg, constants):
    """Aerodynamic power P_r = 0.5 rho pi R^2 (v_w^r)^3 C_p(lambda, theta), eq. (2) (kernel).

    Parameters
    ----------
    rotor_speed, relative_wind_speed, pitch_deg : float
        omega_r [rad/s], v_w^r [m/s] (eq. 14), theta [deg].
    constants : ndarray
        :func:`aero_constants`.

    Returns
    -------
    float
        P_r [W]; 0 where v_w^r <= MIN_RELATIVE_WIND.

    """
    if not relative_wind_speed > MIN_RELATIVE_WIND:
        return 0.0
    lam = rotor_speed * constants[AERO_RADIUS] / relative_wind_speed            # eq. (4)
    return (constants[AERO_HALF_RHO_AREA] * math.pow(relative_wind_speed, constants[AERO_CUBE])
            * power_coefficient_scalar(lam, pitch_deg))


@kernel(error_model='numpy')
def aerodynamic_torque_scalar(rotor_speed, relative_wind_speed, pitch_deg, constants):
    """Aerodynamic torque T_r = P_r / max(omega_r, guard) of eq. (1) (kernel).

    Same arguments as :func:`aerodynamic_power_scalar`; the guard is
    ``constants[AERO_GUARD]`` (a NaN rotor speed gives NaN, as ``np.maximum``).
    """
    guard = constants[AERO_GUARD]
    speed = guard if rotor_speed < guard else rotor_speed
    return aerodynamic_power_scalar(rotor_speed, relative_wind_speed, pitch_deg,
                                    constants) / speed


@kernel(error_model='numpy')
def aero_outputs(rotor_speed, wind_speed, tower_velocity, pitch_deg, constants, out):
    """Aerodynamic quantities of one plant state, written into `out` (kernel).

    The same values, bit for bit, as :meth:`vswt_plant.model.TurbineModel.outputs`
    gives for a single state.

    Parameters
    ----------
    rotor_speed : float
        omega_r = x1 [rad/s].
    wind_speed : float
        Free-stream wind v_w [m/s].
    tower_velocity : float
        d(xi)/dt = x5 [m/s].
    pitch_deg : float
        theta = x6 [deg].
    constants : ndarray
        :func:`aero_constants`.
    out : ndarray, shape (>= 6,)
        Receives :data:`AERO_OUTPUTS`: v_w^r (eq. 14), lambda (eq. 4), C_p (eq. 3),
        T_r (eq. 1), P_r (eq. 2) and F_t = T_r / R (eq. 5).

    """
    vr = wind_speed - tower_velocity                                            # eq. (14)
    radius = constants[AERO_RADIUS]
    lam = tip_speed_ratio_scalar(rotor_speed, vr, radius)
    torque = aerodynamic_torque_scalar(rotor_speed, vr, pitch_deg, constants)
    out[0] = vr
    out[1] = lam
    out[2] = power_coefficient_scalar(lam, pitch_deg)
    out[3] = torque
    out[4] = aerodynamic_power_scalar(rotor_speed, vr, pitch_deg, constants)
    out[5] = torque / radius


# ----------------------------------------------------------------------------------
# Element-wise kernels behind the vectorised functions (flat float64 arrays)
# ----------------------------------------------------------------------------------
@kernel(error_model='numpy')
def _tip_speed_ratio_array(rotor_speed, relative_wind_speed, rotor_radius, out):
    for i in range(out.size):
        out[i] = tip_speed_ratio_scalar(rotor_speed[i], relative_wind_speed[i], rotor_radius)


@kernel(error_model='numpy')
def _power_coefficient_array(tip_speed_ratio, pitch_deg, out):
    for i in range(out.size):
        out[i] = power_coefficient_scalar(tip_speed_ratio[i], pitch_deg[i])


@kernel(error_model='numpy')
def _aerodynamic_power_array(rotor_speed, relative_wind_speed, pitch_deg, constants, out):
    for i in range(out.size):
        out[i] = aerodynamic_power_scalar(rotor_speed[i], relative_wind_speed[i],
                                          pitch_deg[i], constants)


@kernel(error_model='numpy')
def _aerodynamic_torque_array(rotor_speed, relative_wind_speed, pitch_deg, constants, out):
    for i in range(out.size):
        out[i] = aerodynamic_torque_scalar(rotor_speed[i], relative_wind_speed[i],
                                           pitch_deg[i], constants)


def _elementwise(array_kernel, arrays, *extra):
    """Broadcast `arrays` (as float64), run `array_kernel` flat, return numpy's shapes.

    A 0-d result is returned as a numpy scalar, as the numpy expressions these functions
    replaced did.
    """
    flat = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    out = np.empty(flat[0].shape)
    array_kernel(*(np.ravel(a) for a in flat), *extra, out.reshape(-1))
    return out[()] if out.ndim == 0 else out


def relative_wind_speed(wind_speed, tower_velocity):
    """Relative wind at the rotor v_w^r = v_w - d(xi)/dt, eq. (14).

    Parameters
    ----------
    wind_speed : float or array_like
        Free-stream hub wind v_w [m/s].
    tower_velocity : float or array_like
        Tower-top fore-aft velocity d(xi)/dt [m/s], positive downwind.

    Returns
    -------
    float or ndarray
        v_w^r [m/s].

    """
    return np.subtract(wind_speed, tower_velocity)


def tip_speed_ratio(rotor_speed, relative_wind_speed, rotor_radius):
    """Tip speed ratio lambda = omega_r R / v_w^r, eq. (4).

    Parameters
    ----------
    rotor_speed : float or array_like
        omega_r [rad/s].
    relative_wind_speed : float or array_like
        v_w^r [m/s], eq. (14).
    rotor_radius : float
        R [m].

    Returns
    -------
    float or ndarray
        lambda [-]; ``inf`` (signed like omega_r, ``nan`` for omega_r = 0)
        where v_w^r <= 0.

    """
    return _elementwise(_tip_speed_ratio_array, (rotor_speed, relative_wind_speed),
                        float(rotor_radius))


def power_coefficient(tip_speed_ratio, pitch_deg):
    r"""Power coefficient C_p(lambda, theta), eq. (3).

    .. math::

        C_p = \{0.5 - 0.0167(\theta - 2)\}
              \sin\frac{\pi(\lambda + 0.1)}{18 - 0.3(\theta - 2)}
              - 0.00184 (\lambda - 3)(\theta - 2)

    Parameters
    ----------
    tip_speed_ratio : float or array_like
        lambda [-].
    pitch_deg : float or array_like
        Blade pitch theta [**deg**].

    Returns
    -------
    float or ndarray
        C_p [-].  At theta = 0 its maximum is 0.5567 at lambda = 9.442 (see
        :func:`optimal_power_coefficient`), not exactly the 0.55 at 9.5 read
        from the paper's Fig. 5.

    """
    return _elementwise(_power_coefficient_array, (tip_speed_ratio, pitch_deg))


def thrust_coefficient(tip_speed_ratio, pitch_deg):
    """Thrust coefficient C_t = C_p / lambda, eq. (6).

    Parameters
    ----------
    tip_speed_ratio : float or array_like
        lambda [-]; C_t is singular at lambda = 0 (``inf``/``nan`` there).
    pitch_deg : float or array_like
        theta [deg].

    Returns
    -------
    float or ndarray
        C_t [-].

    """
    lam = np.asarray(tip_speed_ratio, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        ct = power_coefficient(lam, pitch_deg) / lam
    return ct[()] if np.ndim(ct) == 0 else ct


def aerodynamic_power(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                      air_density):
    """Aerodynamic power P_r = 0.5 rho pi R^2 (v_w^r)^3 C_p(lambda, theta), eq. (2).

    Parameters
    ----------
    rotor_speed : float or array_like
        omega_r [rad/s].
    relative_wind_speed : float or array_like
        v_w^r [m/s] (eq. 14; see the module notes on which wind enters).
    pitch_deg : float or array_like
        theta [deg].
    rotor_radius : float
        R [m].
    air_density : float
        rho [kg/m^3].

    Returns
    -------
    float or ndarray
        P_r [W]; 0 where v_w^r <= MIN_RELATIVE_WIND.

    """
    return _elementwise(_aerodynamic_power_array,
                        (rotor_speed, relative_wind_speed, pitch_deg),
                        aero_constants(float(rotor_radius), float(air_density)))


def aerodynamic_torque(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                       air_density, min_rotor_speed=0.01):
    """Aerodynamic torque T_r = P_r / omega_r, eq. (1), with a speed guard.

    Eq. (1) is singular at omega_r = 0 while P_r is not zero there
    (C_p(0, theta) != 0, e.g. C_p(0, 0) = -0.0020), so the torque is computed
    as ``P_r / max(omega_r, min_rotor_speed)``.  Above the guard this is
    eq. (1) exactly; below it (start-up from rest, or a reversing rotor, where
    eq. (3) is not a valid fit anyway) the torque stays finite.

    Parameters
    ----------
    rotor_speed : float or array_like
        omega_r [rad/s].
    relative_wind_speed : float or array_like
        v_w^r [m/s].
    pitch_deg : float or array_like
        theta [deg].
    rotor_radius : float
        R [m].
    air_density : float
        rho [kg/m^3].
    min_rotor_speed : float, optional
        Guard [rad/s] (``TurbineParameters.min_rotor_speed_for_aero``).

    Returns
    -------
    float or ndarray
        T_r [N m], rotor side.

    """
    return _elementwise(_aerodynamic_torque_array,
                        (rotor_speed, relative_wind_speed, pitch_deg),
                        aero_constants(float(rotor_radius), float(air_density),
                                       float(min_rotor_speed)))


def thrust_force(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                 air_density, min_rotor_speed=0.01):
    """Rotor thrust F_t = 0.5 rho pi R^2 (v_w^r)^2 C_t(lambda, theta), eq. (5).

    With C_t = C_p / lambda (eq. 6) and lambda = omega_r R / v_w^r (eq. 4),
    eq. (5) is identically F_t = P_r / (omega_r R) = T_r / R; it is computed
    that way, with the same rotor-speed guard as :func:`aerodynamic_torque`
    (C_t is singular at lambda = 0).

    Parameters
    ----------
    rotor_speed : float or array_like
        omega_r [rad/s].
    relative_wind_speed : float or array_like
        v_w^r [m/s].
    pitch_deg : float or array_like
        theta [deg].
    rotor_radius : float
        R [m].
    air_density : float
        rho [kg/m^3].
    min_rotor_speed : float, optional
        Guard [rad/s].

    Returns
    -------
    float or ndarray
        F_t [N]; 0 where v_w^r <= 0.

    """
    return aerodynamic_torque(rotor_speed, relative_wind_speed, pitch_deg,
                              rotor_radius, air_density, min_rotor_speed) / rotor_radius


def optimal_power_coefficient(pitch_deg=0.0):
    r"""Maximum of eq. (3) over lambda at a fixed pitch, in closed form.

    Writing eq. (3) as C_p = a sin(pi (lambda + 0.1) / b) - c (lambda - 3)
    with a = 0.5 - 0.0167 (theta - 2), b = 18 - 0.3 (theta - 2) and
    c = 0.00184 (theta - 2), dC_p/dlambda = 0 gives

    .. math::

        \lambda^* = \frac{b}{\pi} \arccos\frac{b c}{\pi a} - 0.1,

    the arccos branch in (0, pi) being the maximum (d2C_p/dlambda2 =
    -a (pi/b)^2 sin(.) < 0 there).

    Parameters
    ----------
    pitch_deg : float, optional
        theta [deg]; a must be > 0 (theta < 31.9 deg) and |bc/(pi a)| <= 1.

    Returns
    -------
    tip_speed_ratio : float
        lambda* [-] (9.4419 at theta = 0).
    power_coefficient : float
        C_p(lambda*, theta) [-] (0.55666 at theta = 0).

    """
    dth = float(pitch_deg) - 2.0
    a = 0.5 - 0.0167 * dth
    b = 18.0 - 0.3 * dth
    c = 0.00184 * dth
    if a <= 0.0 or b <= 0.0:
        raise ValueError(f'pitch_deg = {pitch_deg}: eq. (3) has no interior maximum '
                         'for this pitch (its amplitude or period is not positive)')
    ratio = b * c / (math.pi * a)
    if abs(ratio) > 1.0:
        raise ValueError(f'pitch_deg = {pitch_deg}: eq. (3) has no stationary point in lambda')
    lam = b / math.pi * math.acos(ratio) - 0.1
    return lam, float(power_coefficient(lam, pitch_deg))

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

"""

import math

import numpy as np

__all__ = ['relative_wind_speed', 'tip_speed_ratio', 'power_coefficient',
           'thrust_coefficient', 'aerodynamic_power', 'aerodynamic_torque',
           'thrust_force', 'optimal_power_coefficient']


#: Relative wind [m/s] below which the rotor is taken to be in still air (no aerodynamic
#: power or thrust, lambda infinite). Without it a vanishing positive v_w^r (e.g. 1e-308)
#: overflows lambda = omega_r R / v_w^r to inf and eq. (3) to NaN; the power such a wind
#: carries (P_r ~ omega_r R v^2) is far below anything the model resolves.
MIN_RELATIVE_WIND = 1.0e-3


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
    w = np.asarray(rotor_speed, dtype=float)
    v = np.asarray(relative_wind_speed, dtype=float)
    moving = v > MIN_RELATIVE_WIND
    with np.errstate(divide='ignore', invalid='ignore'):
        lam = np.where(moving, w * rotor_radius / np.where(moving, v, 1.0),
                       np.sign(w) * np.inf)
    return lam[()] if lam.ndim == 0 else lam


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
    lam = np.asarray(tip_speed_ratio, dtype=float)
    dth = np.asarray(pitch_deg, dtype=float) - 2.0
    cp = ((0.5 - 0.0167 * dth) * np.sin(np.pi * (lam + 0.1) / (18.0 - 0.3 * dth))
          - 0.00184 * (lam - 3.0) * dth)
    return cp[()] if cp.ndim == 0 else cp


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
    v = np.asarray(relative_wind_speed, dtype=float)
    moving = v > MIN_RELATIVE_WIND
    vpos = np.where(moving, v, 0.0)
    lam = np.asarray(rotor_speed, dtype=float) * rotor_radius / np.where(moving, v, 1.0)
    power = (0.5 * air_density * math.pi * rotor_radius ** 2 * vpos ** 3
             * power_coefficient(lam, pitch_deg))
    power = np.where(moving, power, 0.0)
    return power[()] if power.ndim == 0 else power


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
    power = aerodynamic_power(rotor_speed, relative_wind_speed, pitch_deg,
                              rotor_radius, air_density)
    torque = power / np.maximum(np.asarray(rotor_speed, dtype=float), min_rotor_speed)
    return torque[()] if np.ndim(torque) == 0 else torque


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

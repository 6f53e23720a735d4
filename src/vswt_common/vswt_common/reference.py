"""Rotor-speed references of the two control regions.

Region II (torque control) tracks the optimal rotor speed of eq. (24);
Region III (pitch control) holds the rated rotor speed; :func:`reference_rotor_speed`
picks the region's.

"""

import numpy as np

__all__ = ['optimal_rotor_speed', 'rated_rotor_speed', 'reference_rotor_speed']


def optimal_rotor_speed(wind_speed, params, tip_speed_ratio=None):
    """Optimal rotor speed omega_r,opt = lambda_opt v_w / R, eq. (24).

    This is the Region II reference of the paper, e.g.
    ``(9.5 / 63) * (4 sin(0.1 t) + 7)``.  It is not clipped at the rated rotor
    speed: with lambda_opt = 9.5 it exceeds omega_r,nom = 1.26 rad/s above
    v_w = 1.26 * 63 / 9.5 = 8.36 m/s, and the paper's Region II wind goes up
    to 11 m/s.

    Parameters
    ----------
    wind_speed : float or array_like
        Hub-height free-stream wind speed v_w [m/s].
    params : TurbineParameters
        Supplies R and the default lambda_opt.
    tip_speed_ratio : float, optional
        lambda_opt to use instead of ``params.optimal_tip_speed_ratio``.

    Returns
    -------
    float or ndarray
        omega_r,opt [rad/s], same shape as `wind_speed`.

    """
    lam = params.optimal_tip_speed_ratio if tip_speed_ratio is None else tip_speed_ratio
    result = lam * np.asarray(wind_speed, dtype=float) / params.rotor_radius
    return float(result) if result.ndim == 0 else result


def rated_rotor_speed(params):
    """Rated rotor speed omega_r,rated [rad/s], the Region III reference.

    Parameters
    ----------
    params : TurbineParameters

    Returns
    -------
    float

    """
    return float(params.rated_rotor_speed)


def reference_rotor_speed(wind_speed, region, params):
    """Rotor-speed reference omega_ref of a control region as a function of the wind.

    Region II (torque control): omega_ref = omega_r,opt = lambda_opt v_w / R, eq. (24),
    not capped at the rated rotor speed (the paper's Region II reference exceeds it above
    8.36 m/s, see :func:`optimal_rotor_speed`). Region III (pitch control): the rated rotor
    speed omega_r,rated of Table A1, whatever the wind. It is the reference the reports
    score tracking against and the live view draws.

    Parameters
    ----------
    wind_speed : float or array_like
        Hub-height free-stream wind speed v_w [m/s].
    region : {2, 3}
        Control region of the scenario.
    params : TurbineParameters
        Supplies R, lambda_opt and omega_r,rated.

    Returns
    -------
    float or ndarray
        omega_ref [rad/s], same shape as `wind_speed`.

    Raises
    ------
    ValueError
        For a region other than 2 or 3.

    """
    if region == 2:
        return optimal_rotor_speed(wind_speed, params)
    if region == 3:
        result = np.full(np.shape(wind_speed), rated_rotor_speed(params))
        return float(result) if result.ndim == 0 else result
    raise ValueError(f'region {region}: the rotor-speed reference is defined for regions 2 '
                     'and 3')

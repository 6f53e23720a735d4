"""The plant model as it was before the compiled kernels: the reference of the kernel tests.

Only for tests: ``test_kernels_plant`` and ``test_kernels_observers`` compare the kernels
with these pure-Python copies bit for bit.
"""

import math

from vswt_plant.aero import MIN_RELATIVE_WIND


def ref_friction_scalar(w, coulomb, stiction, viscous, stiction_velocity):
    """Return eq. (19) on floats (the former friction._friction_scalar)."""
    if w == 0.0:
        return 0.0
    s = 1.0 if w > 0.0 else -1.0
    r = w / stiction_velocity
    return (coulomb + (stiction - coulomb) * math.exp(-r * r)) * s + viscous * w


def ref_scalar_rhs(model, uncertainty=None):
    """Return the pure-float right-hand side closure (the former TurbineModel._scalar_rhs)."""
    p = model.params
    A11, A12, A13 = model.A11, model.A12, model.A13
    A21, A22, A23, A28 = model.A21, model.A22, model.A23, model.A28
    A32, A54, A55 = model.A32, model.A54, model.A55
    A76, A77, A88, g7, g8 = model.A76, model.A77, model.A88, model.g7, model.g8
    R = p.rotor_radius
    k_aero = 0.5 * p.air_density * math.pi * p.rotor_radius ** 2
    inv_Jr, inv_Jg = 1.0 / p.rotor_inertia, 1.0 / p.generator_inertia
    inv_RMt = 1.0 / (R * p.tower_mass)
    guard = p.min_rotor_speed_for_aero
    min_wind = MIN_RELATIVE_WIND
    sin, pi = math.sin, math.pi
    if uncertainty is None:
        fric = None
        amp = 0.0
        freq = 0.0
        gains = (0.0,) * 8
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
            d1 -= ref_friction_scalar(x1, *fric) * inv_Jr
            d2 -= ref_friction_scalar(x2, *fric) * inv_Jg
        if has_dist:
            s = amp * sin(freq * t)
            return [d1 + G1 * s, d2 + G2 * s, d3 + G3 * s, d4 + G4 * s,
                    d5 + G5 * s, d6 + G6 * s, d7 + G7 * s, d8 + G8 * s]
        return [d1, d2, d3, d4, d5, d6, d7, d8]

    return rhs


def ref_power_coefficient_and_slope(tip_speed_ratio, pitch_deg):
    """Return eq. (3) and dC_p/dlambda as the wind estimator wrote them out."""
    dth = float(pitch_deg) - 2.0
    amp = 0.5 - 0.0167 * dth
    period = 18.0 - 0.3 * dth
    arg = math.pi * (tip_speed_ratio + 0.1) / period
    cp = amp * math.sin(arg) - 0.00184 * (tip_speed_ratio - 3.0) * dth
    slope = amp * math.cos(arg) * math.pi / period - 0.00184 * dth
    return cp, slope

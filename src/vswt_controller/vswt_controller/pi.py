r"""Proportional-integral pitch controller of Region III, eq. (85).

.. math::

    u_1 = \theta_{ref} = K_p e_1 + K_i \int_0^t e_1\,dt,
    \qquad e_1 = \omega_r - \omega_{rated},
    \qquad K_p = -1.024,\; K_i = -1.01

while the generator torque demand is held at its rated value
P_e,nom / omega_g,nom = 40680.17 N m (section "Pitch Control Region").

Open points and how they are settled (evidence in ``docs/controllers_linear.md``)
------------------------------------------------------------------------------
* **Sign of e1.** In the C_p fit of eq. (3), more pitch means less aerodynamic torque
  throughout Region III, so a rotor that runs too fast needs *more* pitch. With the printed
  e1 = omega_r - omega_rated and negative gains an overspeed *lowers* the pitch demand:
  positive feedback. ``error='reference_minus_measured'`` (e1 = omega_rated - omega_r)
  with the printed negative gains is the negative-feedback law.
* **Pitch unit.** The gains are read as degrees of pitch per rad/s of error
  (``output_units='deg'``, the unit of the paper's pitch limits and of eq. 3) or as
  radians (``'rad'``: multiplied by 180/pi before the command, which is in degrees).

Discretisation and anti-windup
------------------------------
The integral is updated once per control period with the error held over the period,
I_{k+1} = I_k + T e_k, which is the exact (zero-order-hold) discretisation of K_i/s; the
command is theta_k = K_p e_k + K_i I_k. The command is clipped to the pitch limits
[min_pitch_deg, max_pitch_deg] of ``config/turbine.yaml`` (0-25 deg). Anti-windup is
conditional integration (``anti_windup='clamp'``): in a period whose unclipped command
is beyond a limit, the integral is not updated if the update would push the command
further beyond it. ``'none'`` integrates regardless.

"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from vswt_common.jit import kernel
from vswt_common.parameters import check_fields, param

from .qft import ANTI_WINDUP, ERROR_CONVENTIONS, ERROR_SIDES, PITCH_UNITS, speed_error

__all__ = ['PiParameters', 'PiController', 'KP_PAPER', 'KI_PAPER']

#: Gains of eq. (85) as printed.
KP_PAPER = -1.024
KI_PAPER = -1.01


@kernel
def pi_law(e, integral, scale, kp, ki, lower, upper, period, clamp):
    """One period of eq. (85) with conditional integration.

    Returns ``(u_sat, u, integral)``: the command clipped to ``[lower, upper]`` (Python's
    ``min(max(u, lower), upper)``), the unclipped one, and the integral advanced by
    ``period e`` unless ``clamp`` holds it (the update would push u further out).
    """
    u = scale * (kp * e + ki * integral)
    u_sat = lower if lower > u else u
    u_sat = upper if upper < u_sat else u_sat
    step = period * e
    hold = clamp and u_sat != u and (scale * ki * step) * (u - u_sat) > 0.0
    if not hold:
        integral = integral + step
    return u_sat, u, integral


@dataclass(frozen=True)
class PiParameters:
    """Settings of the PI law eq. (85).

    Each field is a ROS parameter of the ``pi`` node; its doc, unit and range are given
    by :func:`~vswt_common.parameters.param` (the one definition). The defaults are the
    printed gains, read with the paper's own conventions where it is silent (error
    omega_r - omega_ref as in eqs 59 and 85, rotor-shaft speed, pitch in degrees):
    the "literal" variant; ``config/variants/corrected/pi.yaml`` holds the documented
    changes (docs/controllers_linear.md).
    """

    kp: float = param(
        KP_PAPER, 'K_p of eq. (85) (pitch per rad/s of e1, in output_units)',
        unit='output_units per rad/s')
    ki: float = param(
        KI_PAPER, 'K_i of eq. (85) (pitch per rad of int e1, in output_units)',
        unit='output_units per rad')
    error: str = param(
        'measured_minus_reference', 'e1 of eq. (85): "measured_minus_reference" is the '
        'printed omega_r - omega_rated, "reference_minus_measured" its negative',
        choices=ERROR_CONVENTIONS)
    error_side: str = param(
        'rotor', 'shaft the speed error is taken on: "rotor" (omega_r, as printed) or '
        '"generator" (N_g times the rotor error)', choices=ERROR_SIDES)
    output_units: str = param(
        'deg', 'unit of K_p e1 + K_i int e1 (the command is sent in degrees; "rad" '
        'multiplies by 180/pi)', choices=PITCH_UNITS)
    anti_windup: str = param(
        'clamp', 'integral at the pitch limits: "clamp" holds it while the clipped command '
        'would wind further out, "none" integrates regardless', choices=ANTI_WINDUP)
    initial_integral: float = param(0.0, 'int e1 dt at t = 0', unit='rad')

    def __post_init__(self):
        check_fields(self, 'pi')

    @classmethod
    def from_mapping(cls, mapping):
        """Build from a mapping of (a subset of) the field names."""
        known = tuple(f.name for f in fields(cls))
        unknown = sorted(str(k) for k in mapping if k not in known)
        if unknown:
            raise ValueError(f"unknown pi parameter(s) {', '.join(unknown)}; "
                             f"known parameters are: {', '.join(known)}")
        return cls(**dict(mapping))


class PiController:
    """The PI pitch law (85) as a sampled controller with clamped integral.

    Parameters
    ----------
    params : TurbineParameters
        Supplies omega_rated, the pitch limits and the rated generator torque.
    period : float
        Control period T [s].
    pi : PiParameters, optional

    Attributes
    ----------
    integral : float
        int e1 dt [rad] so far.
    saturated : bool
        Whether the last command was clipped.

    """

    def __init__(self, params, period, pi=None):
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0 [s]')
        self.params = params
        self.pi = PiParameters() if pi is None else pi
        self.period = float(period)
        self.scale = 180.0 / math.pi if self.pi.output_units == 'rad' else 1.0
        self.integral = self.pi.initial_integral
        self.saturated = False
        self.last_unsaturated_deg = 0.0

    def reset(self):
        """Set the integral back to its initial value."""
        self.integral = self.pi.initial_integral

    def error(self, rotor_speed):
        """e1 [rad/s] for the measured rotor speed."""
        return speed_error(rotor_speed, self.params.rated_rotor_speed, self.pi.error,
                           self.pi.error_side, self.params.gear_ratio)

    def pitch_demand(self, rotor_speed):
        """theta_ref [deg] of this period, clipped; advances the integral."""
        e = self.error(rotor_speed)
        if not math.isfinite(e):
            raise ValueError(f'rotor speed {rotor_speed!r} must be finite')
        p = self.params
        u_sat, u, self.integral = pi_law(e, float(self.integral), self.scale, self.pi.kp,
                                         self.pi.ki, p.min_pitch_deg, p.max_pitch_deg,
                                         self.period, self.pi.anti_windup == 'clamp')
        self.saturated = u_sat != u
        self.last_unsaturated_deg = u
        return u_sat

    def step(self, rotor_speed):
        """Command ``(theta_ref [deg], T_g,ref [N m])`` of one control period."""
        return self.pitch_demand(rotor_speed), float(self.params.rated_generator_torque)

    def __call__(self, t, x):
        """``controller(t, x) -> u`` for :func:`vswt_plant.integrate.simulate` (uses x[0])."""
        import numpy as np
        return np.array(self.step(x[0]))

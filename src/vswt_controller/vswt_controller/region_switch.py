r"""Which region a full-range law is in, and the bumpless transfer between its two laws.

The paper's laws are single-region: a Region II law tracks omega_r,opt = lambda_opt v / R
(eq. 24) below rated, a Region III law holds the rated speed above it. A full-range law
(:mod:`.full_range`) runs one of each and switches between them.

The switch (:class:`RegionSwitch`)
----------------------------------
It acts on the control side's wind (``/wind``: the true wind, an anemometer's or an
estimate) through a first-order low-pass filter

.. math::

    \bar v_k = \bar v_{k-1} + \alpha (v_k - \bar v_{k-1}), \qquad
    \alpha = 1 - e^{-T/\tau},

(the exact discretisation of :math:`\tau \dot{\bar v} = v - \bar v` with the wind held
over the period T), started at the first sample, with hysteresis around the rated wind
v_rated: Region III once :math:`\bar v > v_{rated} + h`, Region II again once
:math:`\bar v < v_{rated} - h`. The first step starts in Region III when
:math:`v_0 \ge v_{rated}`. v_rated is, by default, the turbine's rated wind: the lowest
wind at which the rated generator torque holds the rated speed at minimum pitch
(:func:`vswt_plant.model.holdable_wind_range`, 10.75 m/s for the paper's turbine), the
same split the campaign uses to pick a single-region law by the mean speed.

Why the wind and not the rotor speed and pitch. ROSCO's set-point smoothing switches on
the generator speed and the pitch because its torque law reaches the rated torque at the
rated speed. With the paper's numbers the laws do not meet: the Region II laws run the rotor
at lambda_opt v / R, above the rated 1.26 rad/s from 8.4 m/s on, and SWTC (84) reaches the
rated generator torque only at 1.8 rad/s; the Region III laws hold 1.26 rad/s. A switch on
rotor speed would never hand back (the rotor is above rated at every wind above 8.4 m/s)
and one on torque would hand over at 1.8 rad/s. The wind is what both laws' regions are
defined by. The filter (tau = 5 s) keeps the switch out of the gusts of a few seconds that
the rotor inertia (J_r omega_r / T_r about 19 s at rated) does not follow anyway, and still
follows a change of the mean within a few seconds; the band (+-0.5 m/s) keeps the filtered
wind's remaining ripple from switching back and forth.

The transfer (:class:`CommandTransfer`)
---------------------------------------
At a switch the incoming law is first given the state that continues the command
(:mod:`.full_range`: its integrator back-calculated, its filter states or its integrated
input started from the command last sent; the RBFNN weights of an inactive law are not
adapted). What remains of the difference between the last command u_last and the incoming
law's first command u_new (the laws also hold different fixed inputs: theta_ref = 0 in
Region II, the rated torque in Region III) is added as an offset that fades out linearly
over ``transfer_time``:

.. math::

    u_k = u_{new,k} + \frac{N - j}{N} (u_{last} - u_{new,k_s}), \qquad j = k - k_s,
    \; N = \mathrm{round}(t_{transfer} / T),

so the command of the switching step k_s is u_last itself (no change across the
switch), and in each of the N steps after it the command moves by at most the incoming
law's own change plus |u_last - u_new| / N: at most 2 T_max / N = 713 N m of generator
torque (1.75 % of the rated torque) and 25 deg / N = 0.125 deg of pitch with the default
2 s at 10 ms. Both are clipped to the actuator limits (``saturate_output``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vswt_common.parameters import check_fields, param

__all__ = ['RegionSwitchParameters', 'RegionSwitch', 'CommandTransfer', 'rated_wind_speed']


@dataclass(frozen=True)
class RegionSwitchParameters:
    """Settings of the region switch of a full-range law (ROS names ``switch.*``).

    Each field is a ROS parameter made by :func:`~vswt_common.parameters.param`.
    """

    rated_wind: float = param(
        0.0, 'centre v_rated of the switching band; 0 = the turbine\'s rated wind (the '
        'lowest wind at which the rated generator torque holds the rated speed at minimum '
        'pitch, 10.75 m/s for the paper\'s turbine)', unit='m/s', minimum=0.0)
    hysteresis: float = param(
        0.5, 'half width h of the band: Region III once the filtered wind exceeds '
        'v_rated + h, Region II once it is below v_rated - h', unit='m/s', minimum=0.0)
    time_constant: float = param(
        5.0, 'tau of the first-order low-pass filter of the control-side wind the switch '
        'acts on', unit='s', minimum=0.0, exclusive_minimum=True)
    transfer_time: float = param(
        2.0, 'time over which the difference between the last command and the incoming '
        'law\'s first command fades out linearly (0: none)', unit='s', minimum=0.0)

    def __post_init__(self):
        check_fields(self, 'switch', 'switch.')


def rated_wind_speed(turbine) -> float:
    """Return the turbine's rated wind [m/s]: the lower end of the holdable range."""
    from vswt_plant.model import holdable_wind_range
    return float(holdable_wind_range(turbine)[0])


class RegionSwitch:
    """Low-pass filtered wind with hysteresis: the region (2 or 3) of each step.

    Parameters
    ----------
    settings : RegionSwitchParameters
    turbine : TurbineParameters
        Gives the rated wind when ``settings.rated_wind`` is 0.
    period_s : float
        Control period T [s].

    Attributes
    ----------
    filtered_wind : float
        The filter's output of the last step [m/s] (NaN before the first).
    region : int
        The region of the last step (0 before the first).
    """

    def __init__(self, settings: RegionSwitchParameters, turbine, period_s: float):
        centre = settings.rated_wind or rated_wind_speed(turbine)
        if not math.isfinite(centre):
            raise ValueError('the turbine has no rated wind (the rated torque is never '
                             'reached at the rated speed); set switch.rated_wind')
        if settings.hysteresis >= centre:
            raise ValueError(f'switch.hysteresis = {settings.hysteresis:g} m/s is invalid: '
                             f'must be below the rated wind {centre:g} m/s')
        self.rated_wind = centre
        self.up = centre + settings.hysteresis
        self.down = centre - settings.hysteresis
        self.alpha = -math.expm1(-period_s / settings.time_constant)
        self.filtered_wind = math.nan
        self.region = 0

    def update(self, wind_speed: float) -> int:
        """Filter one wind sample [m/s]; return the region of this step (2 or 3)."""
        v = float(wind_speed)
        if not math.isfinite(v):
            raise ValueError(f'the control-side wind {wind_speed!r} must be finite')
        if self.region == 0:
            self.filtered_wind = v
            self.region = 3 if v >= self.rated_wind else 2
            return self.region
        f = self.filtered_wind + self.alpha * (v - self.filtered_wind)
        self.filtered_wind = f
        if self.region == 2 and f > self.up:
            self.region = 3
        elif self.region == 3 and f < self.down:
            self.region = 2
        return self.region


class CommandTransfer:
    """The offset between the last command and the incoming law's, faded out linearly.

    Parameters
    ----------
    period_s : float
        Control period T [s].
    transfer_time_s : float
        Fade time [s]; 0 switches without an offset.
    """

    def __init__(self, period_s: float, transfer_time_s: float):
        self.steps = int(round(transfer_time_s / period_s))
        self.offset = (0.0, 0.0)
        self.left = 0

    def start(self, last: tuple[float, float], first: tuple[float, float]) -> None:
        """Begin a transfer from command ``last`` to the incoming law's ``first``."""
        self.offset = (last[0] - first[0], last[1] - first[1])
        self.left = self.steps

    def apply(self, pitch_deg: float, torque: float) -> tuple[float, float]:
        """Return the command with this step's share of the offset added."""
        if self.left <= 0:
            return pitch_deg, torque
        w = self.left / self.steps
        self.left -= 1
        return pitch_deg + w * self.offset[0], torque + w * self.offset[1]

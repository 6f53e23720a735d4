"""Run metrics computed from a recorded bag alone (no ROS runtime needed).

Tracking figures are reported over the whole run and after the start-up transient
(``t > transient``), with the time spent at actuator limits beside them: the start-up
error dominates a whole-run RMS and hides what a setting does later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import vswt_bag as bag
from vswt_common import topics
from vswt_common.reference import optimal_rotor_speed, rated_rotor_speed
from vswt_common.state import STATE_NAMES

from .loads import time_at_limits

#: Recorded fields per topic: topic -> (array name prefix, fields)
FIELDS = {
    topics.WIND: ('wind', ('wind_speed',)),
    topics.ROTOR_SPEED: ('measured', ('rotor_speed',)),
    topics.COMMAND: ('command', ('pitch_ref_deg', 'generator_torque_ref')),
    topics.PLANT_STATE: ('truth', STATE_NAMES + ('wind_speed', 'power_coefficient',
                                                 'tip_speed_ratio', 'aerodynamic_torque',
                                                 'electrical_power', 'thrust_force')),
}


@dataclass
class Series:
    """Time series of one topic: ``time`` [s] and one array per field."""

    time: np.ndarray
    values: dict

    def __getitem__(self, name):
        return self.values[name]


def load_series(bag_dir, wanted=FIELDS) -> dict[str, Series]:
    """Decode the wanted topics of a bag into numpy arrays, by header stamp."""
    rows: dict[str, list] = {t: [] for t in wanted}
    for topic, _log_ns, msg in bag.iter_decoded(bag_dir, topics=list(wanted)):
        _, fields = wanted[topic]
        stamp = msg.header.stamp
        rows[topic].append((stamp.sec + stamp.nanosec * 1e-9,
                            *(getattr(msg, f) for f in fields)))
    out = {}
    for topic, data in rows.items():
        _, fields = wanted[topic]
        arr = np.array(data, dtype=float).reshape(-1, 1 + len(fields))
        out[topic] = Series(arr[:, 0], {f: arr[:, i + 1] for i, f in enumerate(fields)})
    return out


def mean(x) -> float:
    """Return the mean of ``x`` (NaN if empty)."""
    x = np.asarray(x, dtype=float)
    return float(np.mean(x)) if x.size else float('nan')


def rms(x) -> float:
    """Return the root mean square of ``x`` (NaN if empty)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float('nan')


def tracking_metrics(series: dict[str, Series], turbine, region: int,
                     transient: float = 10.0) -> dict:
    """RMS of omega_r - omega_ref (whole run and t > transient), power, time at limits."""
    wind = series[topics.WIND]
    meas = series[topics.ROTOR_SPEED]
    cmd = series[topics.COMMAND]
    truth = series[topics.PLANT_STATE]
    n = min(len(wind.time), len(meas.time))
    t = meas.time[:n]
    if region == 2:
        ref = optimal_rotor_speed(wind['wind_speed'][:n], turbine)
    else:
        ref = np.full(n, rated_rotor_speed(turbine))
    err = meas['rotor_speed'][:n] - ref
    late = t > transient
    tq = cmd['generator_torque_ref']
    pitch = cmd['pitch_ref_deg']
    period = float(np.median(np.diff(t))) if n > 1 else 0.0
    limits = time_at_limits(cmd.time, tq, pitch, turbine, period=period)
    power = truth['electrical_power']
    return {
        'region': region,
        'steps': int(n),
        'horizon_s': float(t[-1] + period) if n else 0.0,
        'transient_s': transient,
        'rms_tracking_error': rms(err),
        'rms_tracking_error_after_transient': rms(err[late]),
        'max_abs_tracking_error_after_transient':
            float(np.max(np.abs(err[late]))) if late.any() else float('nan'),
        'mean_electrical_power': mean(power),
        'mean_electrical_power_after_transient': mean(power[truth.time > transient]),
        **limits,
    }

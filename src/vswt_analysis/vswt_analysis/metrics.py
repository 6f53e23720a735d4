"""The metrics every analysis shares: RMS, means, largest values, time at the limits.

One definition each: :func:`rms`, :func:`mean`, :func:`max_abs` (NaN for an empty input),
:func:`sample_period` (median stamp step), :func:`time_at_limits` (time the commands spent
at the actuator bounds) and :func:`tracking_metrics` (the tracking figures of Table 2 and
the scenario sets). Nothing here imports rclpy.

Tracking figures are reported over the whole run and after the start-up transient
(``t > transient``), with the time spent at actuator limits beside them: the start-up
error dominates a whole-run RMS and hides what a setting does later.
"""

from __future__ import annotations

import math

import numpy as np

from vswt_common import topics
from vswt_common.reference import reference_rotor_speed

from .series import Series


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
    """RMS of omega_r - omega_ref (whole run and t > transient), power, time at limits.

    omega_ref of Region II is eq. (24) on the true wind (``/truth/plant_state``'s
    ``wind_speed``), whatever wind the control side got (docs/wind_measurement.md).
    """
    meas = series[topics.ROTOR_SPEED]
    cmd = series[topics.COMMAND]
    truth = series[topics.PLANT_STATE]
    n = min(len(truth.time), len(meas.time))
    t = meas.time[:n]
    ref = reference_rotor_speed(np.asarray(truth['wind_speed'][:n], float), region, turbine)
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


def sample_period(time) -> float:
    """Return the step of the grid: median difference of the stamps [s] (NaN below 2 samples).

    Raises
    ------
    ValueError
        If the stamps do not increase.

    """
    t = np.asarray(time, dtype=float)
    if t.size < 2:
        return math.nan
    dt = np.diff(t)
    if not np.all(dt > 0.0):
        raise ValueError('the time stamps must increase strictly')
    return float(np.median(dt))


#: A command within these of a bound is at the bound (relative for torque, deg for pitch).
TORQUE_LIMIT_TOLERANCE = 1e-6


PITCH_LIMIT_TOLERANCE_DEG = 1e-3


def time_at_limits(time, generator_torque_ref, pitch_ref_deg, turbine,
                   period: float | None = None) -> dict[str, float]:
    """Time the commands spent at the actuator bounds [s].

    A command counts when |T_g,ref| >= max_generator_torque (to 1e-6 of it), theta_ref
    >= max_pitch_deg or theta_ref <= min_pitch_deg (to 1e-3 deg: a controller that holds
    its own copy of a limit, e.g. ROSCO's PC_MaxPit printed to 5 digits in radians and
    passed as float32, sits within 2e-4 deg of it); each sample stands for one step
    ``period`` (default: :func:`sample_period` of `time`).

    Returns
    -------
    dict
        ``time_at_torque_limit_s``, ``time_at_max_pitch_s``, ``time_at_min_pitch_s``
        (NaN when the step is unknown).

    """
    t = np.asarray(time, dtype=float)
    tq = np.asarray(generator_torque_ref, dtype=float)
    pitch = np.asarray(pitch_ref_deg, dtype=float)
    check_same_length(t, tq, pitch)
    dt = sample_period(t) if period is None else float(period)
    tmax = turbine.max_generator_torque
    at = {'time_at_torque_limit_s': np.abs(tq) >= tmax - TORQUE_LIMIT_TOLERANCE * tmax,
          'time_at_max_pitch_s': pitch >= turbine.max_pitch_deg - PITCH_LIMIT_TOLERANCE_DEG,
          'time_at_min_pitch_s': pitch <= turbine.min_pitch_deg + PITCH_LIMIT_TOLERANCE_DEG}
    return {k: float(np.count_nonzero(v) * dt) if math.isfinite(dt) else math.nan
            for k, v in at.items()}


def check_same_length(*arrays) -> None:
    """Raise ValueError unless every array has the same shape."""
    sizes = {np.shape(a) for a in arrays}
    if len(sizes) > 1:
        raise ValueError(f'time series of different shapes: {sorted(sizes)}')


def max_abs(x) -> float:
    """Return the largest absolute value of ``x`` (NaN if empty)."""
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else math.nan

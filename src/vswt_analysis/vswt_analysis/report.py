"""``vswt report BAG``: metrics and plots of a recorded run, computed without ROS.

The bag is decoded by mcap-ros2-support from the bag's own message definitions, so a bag
copied to a machine without ROS (only this package, vswt_common, numpy, matplotlib, mcap,
mcap-ros2-support and rainflow) is analysed the same way. Nothing here imports rclpy.

Metrics (``metrics.json``; NaN is written as null):

* tracking: RMS of omega_r - omega_ref over the whole run and for t > transient, the
  largest |error| after the transient. omega_r is the measured rotor speed
  (``/rotor_speed``, else the true x1); omega_ref is omega_r,opt = lambda_opt v_w / R
  (eq. 24, from the recorded wind) in Region II and the rated rotor speed in Region III;
* power: mean electrical power P_e = T_g omega_g (eq. 16) and mean aerodynamic power;
* time at limits: |T_g,ref| at the torque bound, theta_ref at the pitch bounds, commands
  the plant had to clip;
* actuator effort: pitch travel, the integral of |theta_dot| dt (true x7; from the
  commands, the sum of |delta theta_ref|), RMS generator torque rate dT_g/dt (true x8) and
  RMS commanded torque rate;
* loads (``loads`` for the whole run, ``loads_after_transient`` for t > transient; the
  flat dicts of :func:`vswt_analysis.loads.load_metrics`, see docs/loads.md): damage-
  equivalent loads and largest values of the tower-base moment M_tb = K_t xi H and of the
  shaft torque T_s = K_s delta + D_s (omega_r - omega_g / N_g), pitch travel, torque
  rates, energy, mean power and time at limits, from the plant state (that of ``--truth``
  when given) and the commands;
* estimation (when ``/state_estimate`` or ``/disturbance_estimate`` is in the bag): RMS of
  estimate - truth for each of the 8 states and disturbance components, whole run and
  after the transient. The truth is the bag's own ``/truth/plant_state`` or that of
  ``--truth BAG`` (e.g. the original bag of a ``vswt replay --rerun``), matched by stamp;
  with ``--truth`` the largest difference from the estimates recorded there is reported too.

The operating region comes from ``--region``, else from the run directory around the bag
(``summary.json`` of ``vswt run`` / ``vswt replay --rerun``, or the scenario file it
names), else Region II with a warning.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from vswt_common import topics
from vswt_common.reference import reference_rotor_speed
from vswt_common.state import STATE_SYMBOLS, STATE_UNITS

from . import loads
from .metrics import max_abs, mean, rms
from .series import STATE_FIELDS, TOPIC_FIELDS, RunData, Series, load_run

DEFAULT_TRANSIENT_S = 10.0


class ReportError(Exception):
    """The report cannot be made; the message is one line naming the problem and the fix."""


# ------------------------------------------------------------------------------------ data


# --------------------------------------------------------------------------------- metrics


def control_period_s(run: RunData) -> float:
    """Return the step of the recorded grid: median stamp difference of the step topics."""
    for topic in (topics.ROTOR_SPEED, topics.COMMAND, topics.PLANT_STATE, topics.WIND,
                  topics.STATE_ESTIMATE):
        s = run.get(topic)
        if s is not None and len(s) > 1:
            return float(np.median(np.diff(s.stamps))) * 1e-9
    return math.nan


def _aligned(a: Series, b: Series) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps both series hold, and the row indexes of each."""
    common, ia, ib = np.intersect1d(a.stamps, b.stamps, assume_unique=True,
                                    return_indices=True)
    return common, ia, ib


def tracking_signals(run: RunData, region: int, turbine) -> dict | None:
    """Time, omega_r, omega_ref and the error on the stamps where both are known."""
    speed = run.get(topics.ROTOR_SPEED)
    speed_field = 'rotor_speed'
    truth = run.get(topics.PLANT_STATE)
    if speed is None and truth is not None:
        speed = truth
    if speed is None:
        return None
    if region == 2:
        wind = truth                   # the true wind, whatever the control side got
        wind_field = 'wind_speed'
        if wind is None:
            wind = run.get(topics.WIND)
        if wind is None:
            return None
        stamps, i_s, i_w = _aligned(speed, wind)
        ref = reference_rotor_speed(np.asarray(wind[wind_field][i_w], float), 2, turbine)
    else:
        stamps, i_s = speed.stamps, np.arange(len(speed))
        ref = reference_rotor_speed(np.zeros(len(stamps)), region, turbine)
    omega = speed[speed_field][i_s]
    return {'stamps': stamps, 'time': stamps * 1e-9, 'omega': omega, 'ref': ref,
            'error': omega - ref}


def compute_metrics(run: RunData, turbine, region: int,
                    transient: float = DEFAULT_TRANSIENT_S, truth: RunData | None = None
                    ) -> dict:
    """Every metric the bag supports (missing topics give no or NaN entries)."""
    period = control_period_s(run)
    m: dict[str, Any] = {'region': int(region), 'transient_s': float(transient),
                         'control_period_s': period}
    steps_src = run.get(topics.ROTOR_SPEED) or run.get(topics.PLANT_STATE) \
        or run.get(topics.COMMAND)
    n = len(steps_src) if steps_src is not None else 0
    m['steps'] = int(n)
    m['horizon_s'] = 0.0
    if steps_src is not None and n:
        m['horizon_s'] = float(steps_src.time[-1] + period) if math.isfinite(period) \
            else float(steps_src.time[-1])
    m['controllers'] = list(run.controllers)

    tr = tracking_signals(run, region, turbine)
    if tr is not None:
        late = tr['time'] > transient
        m['reference'] = ('omega_r,opt = lambda_opt v_w / R (eq. 24)' if region == 2
                          else 'rated rotor speed omega_r,nom')
        m['rms_tracking_error'] = rms(tr['error'])
        m['rms_tracking_error_after_transient'] = rms(tr['error'][late])
        m['max_abs_tracking_error_after_transient'] = max_abs(tr['error'][late])

    plant = (truth.get(topics.PLANT_STATE) if truth is not None else None) \
        or run.get(topics.PLANT_STATE)
    own_plant = plant
    if own_plant is not None:
        m['plant_from'] = 'bag' if run.get(topics.PLANT_STATE) is not None else 'truth bag'
        late = own_plant.time > transient
        m['mean_electrical_power'] = mean(own_plant['electrical_power'])
        m['mean_electrical_power_after_transient'] = mean(own_plant['electrical_power'][late])
        m['mean_aerodynamic_power'] = mean(own_plant['aerodynamic_power'])
        m['pitch_travel_deg'] = loads.pitch_travel(own_plant.time, own_plant['pitch_rate_deg'],
                                                   period=period)
        m['rms_generator_torque_rate'] = loads.rate_rms(own_plant.time,
                                                        own_plant['generator_torque'])
        m['saturated_commands'] = int(np.count_nonzero(own_plant['command_saturated'] > 0.5))

    cmd = run.get(topics.COMMAND)
    if cmd is not None:
        tq, pitch = cmd['generator_torque_ref'], cmd['pitch_ref_deg']
        m.update(loads.time_at_limits(cmd.time, tq, pitch, turbine, period=period))
        m['pitch_ref_travel_deg'] = float(np.sum(np.abs(np.diff(pitch)))) if len(cmd) > 1 \
            else 0.0
        m['rms_generator_torque_ref_rate'] = loads.rate_rms(cmd.time, tq)

    if own_plant is not None or cmd is not None:
        # Loads and actuator effort (vswt_analysis.loads), whole run and t > transient.
        src = {topics.PLANT_STATE: own_plant, topics.COMMAND: cmd}
        m['loads'] = loads.load_metrics(src, turbine)
        m['loads_after_transient'] = loads.load_metrics(src, turbine, after=transient)

    est = run.get(topics.STATE_ESTIMATE)
    if est is not None and plant is not None:
        stamps, ie, it = _aligned(est, plant)
        late = stamps * 1e-9 > transient
        whole, after = {}, {}
        for name in STATE_FIELDS:
            err = est[name][ie] - plant[name][it]
            whole[name] = rms(err)
            after[name] = rms(err[late])
        m['state_estimation_matched_steps'] = int(len(stamps))
        m['rms_state_estimation_error'] = whole
        m['rms_state_estimation_error_after_transient'] = after
    dist = run.get(topics.DISTURBANCE_ESTIMATE)
    if dist is not None and plant is not None:
        stamps, ie, it = _aligned(dist, plant)
        late = stamps * 1e-9 > transient
        err = dist['disturbance'][ie] - plant['disturbance'][it]
        m['disturbance_estimation_matched_steps'] = int(len(stamps))
        m['rms_disturbance_estimation_error'] = [rms(err[:, j]) for j in range(err.shape[1])]
        m['rms_disturbance_estimation_error_after_transient'] = [
            rms(err[late, j]) for j in range(err.shape[1])]
        norm_err = np.linalg.norm(dist['disturbance'][ie], axis=1) \
            - np.linalg.norm(plant['disturbance'][it], axis=1)
        m['rms_disturbance_norm_error'] = rms(norm_err)

    if truth is not None:
        for topic, key, fields in ((topics.STATE_ESTIMATE, 'state_estimate', STATE_FIELDS),
                                   (topics.DISTURBANCE_ESTIMATE, 'disturbance_estimate',
                                    ('disturbance',)),
                                   (topics.COMMAND, 'command',
                                    ('pitch_ref_deg', 'generator_torque_ref'))):
            mine, theirs = run.get(topic), truth.get(topic)
            if mine is None or theirs is None:
                continue
            stamps, ia, ib = _aligned(mine, theirs)
            diff = max((max_abs(mine[f][ia] - theirs[f][ib]) for f in fields), default=math.nan)
            m[f'{key}_max_abs_difference_from_truth_bag'] = diff
            m[f'{key}_matched_steps_with_truth_bag'] = int(len(stamps))
    return m


def json_safe(value):
    """NaN and infinities -> None, numpy scalars -> Python (strict JSON)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


# ------------------------------------------------------------------------- run directory
def run_dir_of(bag_dir: Path) -> Path | None:
    """Return the ``vswt run`` / ``vswt replay --rerun`` directory holding the bag, if any."""
    parent = bag_dir.parent if bag_dir.is_dir() else bag_dir.parent.parent
    return parent if (parent / 'summary.json').is_file() else None


def read_run_summary(bag_dir: Path) -> dict:
    """Return the ``summary.json`` of the run directory of ``bag_dir`` ({} if none)."""
    rd = run_dir_of(bag_dir)
    if rd is None:
        return {}
    try:
        data = json.loads((rd / 'summary.json').read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def region_from_scenario(path: str | os.PathLike) -> int | None:
    """Return the ``region`` of a scenario file's ``/**`` section (None if absent/unreadable)."""
    from vswt_common.config import ConfigError, load_params_file
    try:
        pf = load_params_file(path)
    except ConfigError:
        return None
    for section in ('/**', '**'):
        value = pf.sections.get(section, {}).get('region')
        if isinstance(value, int) and value in (2, 3):
            return value
    return None


def resolve_region(bag_dir: Path, given: int | None) -> tuple[int, str]:
    """(region, where it came from)."""
    if given is not None:
        return given, '--region'
    summary = read_run_summary(bag_dir)
    region = (summary.get('metrics') or {}).get('region') or summary.get('region')
    if region in (2, 3):
        return int(region), 'summary.json'
    scenario = summary.get('scenario_file')
    if scenario:
        candidates = [Path(scenario)]
        rd = run_dir_of(bag_dir)
        if rd is not None and not Path(scenario).is_absolute():
            candidates.append(rd / scenario)
        for c in candidates:
            if c.is_file():
                r = region_from_scenario(c)
                if r is not None:
                    return r, f'scenario {c}'
    rd = run_dir_of(bag_dir)
    if rd is not None and (rd / 'launch.yaml').is_file():
        r = region_from_scenario(rd / 'launch.yaml')
        if r is not None:
            return r, 'launch.yaml'
    return 2, 'default'


def resolve_turbine(path: str | None, bag_dir: Path | None = None):
    """Return the TurbineParameters of the run.

    From ``path``, the run's turbine file, ./config or the installed share. Raises ReportError.
    """
    from vswt_common.turbine import default_turbine_file, load_turbine_parameters
    candidates: list[Path] = []
    if path:
        candidates = [Path(path)]
    else:
        if bag_dir is not None:
            tf = read_run_summary(bag_dir).get('turbine_file')
            if tf and Path(tf).is_file():
                candidates.append(Path(tf))
        here = Path.cwd() / 'config' / 'turbine.yaml'
        if here.is_file():
            candidates.append(here)
        try:
            candidates.append(Path(default_turbine_file()))
        except FileNotFoundError:
            pass
    if not candidates:
        raise ReportError('no turbine parameter file found (./config/turbine.yaml or the '
                          'installed share); pass --turbine FILE')
    try:
        return load_turbine_parameters(candidates[0]), candidates[0]
    except ValueError as exc:
        raise ReportError(str(exc).splitlines()[0]) from None


# ----------------------------------------------------------------------------------- plots
def write_plots(run: RunData, turbine, region: int, out: Path,
                truth: RunData | None = None) -> list[str]:
    """PNG figures of the run (matplotlib, Agg backend); returns the file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    written: list[str] = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)

    plant_src = (truth.get(topics.PLANT_STATE) if truth is not None else None) \
        or run.get(topics.PLANT_STATE)
    tr = tracking_signals(run, region, turbine)
    if tr is not None:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        ax1.plot(tr['time'], tr['omega'], label='omega_r (measured)')
        ax1.plot(tr['time'], tr['ref'], '--', label='omega_ref (%s)' % (
            'eq. 24' if region == 2 else 'rated'))
        est = run.get(topics.STATE_ESTIMATE)
        if est is not None:
            ax1.plot(est.time, est['rotor_speed'], ':', label='omega_r estimate')
        ax1.set_ylabel('rotor speed [rad/s]')
        ax1.legend(loc='best')
        ax1.grid(True)
        ax2.plot(tr['time'], tr['error'])
        ax2.set_ylabel('omega_r - omega_ref [rad/s]')
        ax2.set_xlabel('t [s]')
        ax2.grid(True)
        save(fig, 'tracking.png')

    cmd = run.get(topics.COMMAND)
    own_plant = run.get(topics.PLANT_STATE)
    if cmd is not None or own_plant is not None:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        if cmd is not None:
            ax1.step(cmd.time, cmd['pitch_ref_deg'], where='post', label='theta_ref')
            ax2.step(cmd.time, cmd['generator_torque_ref'], where='post', label='T_g,ref')
        if own_plant is not None:
            ax1.plot(own_plant.time, own_plant['pitch_deg'], label='theta (x6)')
            ax2.plot(own_plant.time, own_plant['generator_torque'], label='T_g (x8)')
        ax1.set_ylabel('pitch [deg]')
        ax2.set_ylabel('generator torque [N m]')
        ax2.set_xlabel('t [s]')
        for ax in (ax1, ax2):
            ax.grid(True)
            ax.legend(loc='best')
        save(fig, 'actuators.png')

    wind = run.get(topics.WIND)
    if own_plant is not None or wind is not None:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        if own_plant is not None:
            ax1.plot(own_plant.time, own_plant['electrical_power'] / 1e6, label='P_e (eq. 16)')
            ax1.plot(own_plant.time, own_plant['aerodynamic_power'] / 1e6, label='P_r (eq. 2)')
            ax1.legend(loc='best')
        ax1.set_ylabel('power [MW]')
        ax1.grid(True)
        if own_plant is not None:
            ax2.plot(own_plant.time, own_plant['wind_speed'], label='true wind (/truth)')
        if wind is not None:
            ax2.plot(wind.time, wind['wind_speed'], '--', label='control side (/wind)')
        ax2.legend(loc='best')
        ax2.set_ylabel('wind v_w [m/s]')
        ax2.set_xlabel('t [s]')
        ax2.grid(True)
        save(fig, 'power_wind.png')

    est = run.get(topics.STATE_ESTIMATE)
    if est is not None:
        fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
        for j, ax in enumerate(axes.flat):
            name = STATE_FIELDS[j]
            if plant_src is not None:
                ax.plot(plant_src.time, plant_src[name], label='truth')
            ax.plot(est.time, est[name], '--', label='estimate')
            ax.set_ylabel(f'{STATE_SYMBOLS[j]} [{STATE_UNITS[j]}]')
            ax.grid(True)
        axes[0, 0].legend(loc='best')
        for ax in axes[-1]:
            ax.set_xlabel('t [s]')
        save(fig, 'state_estimate.png')

    dist = run.get(topics.DISTURBANCE_ESTIMATE)
    if dist is not None:
        fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
        for j, ax in enumerate(axes.flat):
            if plant_src is not None:
                ax.plot(plant_src.time, plant_src['disturbance'][:, j], label='T_Fd (truth)')
            ax.plot(dist.time, dist['disturbance'][:, j], '--', label='estimate')
            ax.set_ylabel(f'T_Fd,{j + 1}')
            ax.grid(True)
        axes[0, 0].legend(loc='best')
        for ax in axes[-1]:
            ax.set_xlabel('t [s]')
        save(fig, 'disturbance_estimate.png')

    timing = run.get(topics.STEP_TIMING)
    if timing is not None:               # a paced run (vswt run --realtime)
        late = timing['lateness_ms']
        over = timing['overrun'] > 0.5
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        ax1.hist(late, bins=60, log=True)
        for q, style in ((50, '-'), (99, '--')):
            ax1.axvline(np.percentile(late, q), color='k', linestyle=style,
                        label=f'p{q} {np.percentile(late, q):.3f} ms')
        ax1.set_xlabel('step start lateness [ms]')
        ax1.set_ylabel('steps')
        ax1.legend(loc='best')
        ax1.grid(True)
        ax2.plot(timing.time, late, lw=0.6, label='lateness')
        ax2.plot(timing.time[over], late[over], 'r.', ms=3,
                 label=f'overrun ({int(over.sum())} of {len(late)} steps)')
        ax2.set_xlabel('t [s]')
        ax2.set_ylabel('lateness [ms]')
        ax2.legend(loc='best')
        ax2.grid(True)
        save(fig, 'lateness.png')
    return written


# ------------------------------------------------------------------------------------ text
def format_metrics(m: dict) -> list[str]:
    """Return the metrics as the text lines of ``vswt report``."""
    def f(key, scale=1.0, fmt='.4f'):
        v = m.get(key)
        return 'n/a' if v is None or not math.isfinite(v) else format(v * scale, fmt)

    tr = f"{m['transient_s']:g}"
    lines = [f"  region {m['region']}, {m['steps']} steps of {m['control_period_s']:g} s "
             f"({m['horizon_s']:.2f} s)" + (f", controller {', '.join(m['controllers'])}"
                                            if m.get('controllers') else '')]
    if 'rms_tracking_error' in m:
        lines.append(f"  RMS(omega_r - omega_ref)   whole run {f('rms_tracking_error')} rad/s"
                     f"   t > {tr} s {f('rms_tracking_error_after_transient')} rad/s")
    if 'mean_electrical_power' in m:
        lines.append(f"  mean electrical power      whole run "
                     f"{f('mean_electrical_power', 1e-6)} MW   t > {tr} s "
                     f"{f('mean_electrical_power_after_transient', 1e-6)} MW")
    if m.get('loads'):
        lines.extend(format_loads(m))       # also time at limits, pitch travel, torque rates
    if 'time_at_torque_limit_s' in m and not m.get('loads'):
        lines.append(f"  time at limits             torque {f('time_at_torque_limit_s', fmt='.2f')}"
                     f" s   pitch max {f('time_at_max_pitch_s', fmt='.2f')} s   pitch min "
                     f"{f('time_at_min_pitch_s', fmt='.2f')} s")
    if ('pitch_travel_deg' in m or 'pitch_ref_travel_deg' in m) and not m.get('loads'):
        lines.append(f"  pitch travel               {f('pitch_travel_deg', fmt='.3f')} deg "
                     f"(commanded {f('pitch_ref_travel_deg', fmt='.3f')} deg)")
    if ('rms_generator_torque_rate' in m or 'rms_generator_torque_ref_rate' in m) \
            and not m.get('loads'):
        lines.append(f"  RMS torque rate            {f('rms_generator_torque_rate', fmt='.1f')} "
                     f"N m/s (commanded {f('rms_generator_torque_ref_rate', fmt='.1f')} N m/s)")
    if 'rms_state_estimation_error' in m:
        e = m['rms_state_estimation_error']
        lines.append('  RMS state estimation error ' + '  '.join(
            f'{sym} {e[name]:.3g}' for sym, name in zip(STATE_SYMBOLS, STATE_FIELDS, strict=False)
            if e.get(name) is not None and math.isfinite(e[name])))
    if 'rms_disturbance_estimation_error' in m:
        lines.append('  RMS disturbance est. error ' + '  '.join(
            f'{v:.3g}' for v in m['rms_disturbance_estimation_error']
            if v is not None and math.isfinite(v)))
    for key in ('state_estimate', 'disturbance_estimate', 'command'):
        k = f'{key}_max_abs_difference_from_truth_bag'
        if k in m:
            lines.append(f"  max |{key} - recorded|   {f(k, fmt='.3g')} over "
                         f"{m[f'{key}_matched_steps_with_truth_bag']} matched steps")
    return lines


#: Rows of the loads block of the text: (key of loads.load_metrics, label, scale, format,
#: unit).
LOAD_ROWS = (
    ('tower_base_del_Nm', 'tower-base DEL', 1e-6, '.4f', 'MN m'),
    ('tower_base_moment_max_abs_Nm', 'tower-base max |M_tb|', 1e-6, '.4f', 'MN m'),
    ('shaft_del_Nm', 'shaft DEL', 1e-6, '.4f', 'MN m'),
    ('shaft_torque_max_abs_Nm', 'shaft max |T_s|', 1e-6, '.4f', 'MN m'),
    ('pitch_travel_deg', 'pitch travel (x7)', 1.0, '.3f', 'deg'),
    ('pitch_ref_travel_deg', 'pitch travel commanded', 1.0, '.3f', 'deg'),
    ('torque_rate_rms_Nm_per_s', 'RMS dT_g/dt (x8)', 1.0, '.1f', 'N m/s'),
    ('torque_ref_rate_rms_Nm_per_s', 'RMS dT_g,ref/dt commanded', 1.0, '.1f', 'N m/s'),
    ('energy_kWh', 'energy', 1.0, '.3f', 'kWh'),
    ('time_at_torque_limit_s', 'time at torque limit', 1.0, '.2f', 's'),
    ('time_at_max_pitch_s', 'time at max pitch', 1.0, '.2f', 's'),
    ('time_at_min_pitch_s', 'time at min pitch', 1.0, '.2f', 's'),
)


def format_loads(m: dict) -> list[str]:
    """Return the loads block of the text: one row per figure, whole run and after the transient."""
    whole, after = m.get('loads'), m.get('loads_after_transient') or {}
    if not whole:
        return []

    def f(d, key, scale, fmt):
        v = d.get(key)
        return 'n/a' if v is None or not math.isfinite(v) else format(v * scale, fmt)

    def exponent(key):
        v = whole.get(key)
        return 'n/a' if v is None else f'{v:g}'

    tr = f"t > {m['transient_s']:g} s"
    lines = [f"  {'loads and actuators':<26} {'whole run':>12} {tr:>12}"]
    for key, label, scale, fmt, unit in LOAD_ROWS:
        lines.append(f"  {label:<26} {f(whole, key, scale, fmt):>12} "
                     f"{f(after, key, scale, fmt):>12}  {unit}")
    lines += ['    M_tb = K_t xi H (tower base), T_s = K_s delta + D_s (omega_r - omega_g/N_g) '
              '(shaft)',
              f"    DEL: rainflow (ASTM E1049-85), Woehler m = "
              f"{exponent('tower_del_wohler_exponent')} (tower), "
              f"{exponent('shaft_del_wohler_exponent')} (shaft), N_eq = 1 Hz x duration"]
    return lines


# ------------------------------------------------------------------------------------- CLI


def _default_out(bag_dir: Path) -> Path:
    rd = run_dir_of(bag_dir)
    if rd is not None:
        return rd / 'report'
    base = bag_dir if bag_dir.is_dir() else bag_dir.with_suffix('')
    return base.parent / (base.name + '-report')


def make_report(bag_arg: str, out: str | None = None, region: int | None = None,
                transient: float = DEFAULT_TRANSIENT_S, truth_arg: str | None = None,
                turbine_file: str | None = None, plots: bool = True) -> tuple[dict, list[str]]:
    """Compute and write the report; returns (metrics.json content, warnings)."""
    from vswt_bag import resolve_bag_arg
    warnings: list[str] = []
    bag_dir = resolve_bag_arg(bag_arg)
    run = load_run(bag_dir)
    s = run.summary
    if s.truncated:
        warnings.append('the bag is truncated; the report covers its complete chunks '
                        f'({s.message_count} messages): ' + '; '.join(s.notes[:1]))
    if not any(run.get(t) is not None for t in TOPIC_FIELDS):
        raise ReportError(f'{bag_dir} holds none of the topics a report needs '
                          f'({", ".join(TOPIC_FIELDS)}); is it a vswt bag?')
    truth_path = truth_arg
    if truth_path is None:
        src = read_run_summary(bag_dir).get('source_bag')
        if src and Path(src).exists() and run.get(topics.PLANT_STATE) is None:
            truth_path = src
    truth = None
    if truth_path is not None:
        truth = load_run(resolve_bag_arg(truth_path))
        if truth.get(topics.PLANT_STATE) is None:
            raise ReportError(f'--truth {truth_path} holds no /truth/plant_state messages; '
                              'pass the bag of the original run')
    region_value, region_src = resolve_region(bag_dir, region)
    if region_src == 'default':
        warnings.append('region unknown (no run directory around the bag); assuming Region '
                        'II: pass --region 2 or 3')
    turbine, turbine_path = resolve_turbine(turbine_file, bag_dir)
    metrics = compute_metrics(run, turbine, region_value, transient, truth)
    out_dir = Path(out) if out else _default_out(bag_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f'cannot create {out_dir}: {exc.strerror}; pass another --out') \
            from None
    written = write_plots(run, turbine, region_value, out_dir, truth) if plots else []
    doc = {
        'bag': str(bag_dir),
        'truth_bag': str(truth.bag) if truth is not None else None,
        'region': region_value,
        'region_source': region_src,
        'turbine_file': str(turbine_path),
        'truncated': bool(s.truncated),
        'topics': {t.name: t.message_count for t in s.topics.values()},
        'metrics': metrics,
        'plots': written,
        'out': str(out_dir),
    }
    doc = json_safe(doc)
    with open(out_dir / 'metrics.json', 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=2)
        f.write('\n')
    return doc, warnings


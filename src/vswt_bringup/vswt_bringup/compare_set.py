"""``vswt compare --set NAME``: every controller on a set of scenarios, by tracking and loads.

A set file (``config/sets/<name>.yaml``, e.g. ``turbulent``) names a base scenario, the mean
wind speeds and seeds of its turbulence, the horizon, the parameter variant of the paper's
laws, and the controllers of each region. The paper's laws are single-region: a mean speed
below the rated wind (eq. (3) at the rated speed and minimum pitch gives the rated torque:
the lower end of :func:`vswt_plant.model.holdable_wind_range`) runs the Region II laws, the
others the Region III laws; ROSCO runs in every case.

Every (mean speed, seed, controller) is one run through :func:`launch.run_scenario`
(``--composed`` puts each run's nodes in one process: same bags, less wall time); every
number comes from the run's bag. The table gives, per mean speed and controller, over the
seeds: the rotor speed error against min(lambda_opt v / R, rated) after the start-up
transient, the largest rotor speed, and after the transient too: the tower-base and shaft
DELs (seeds combined by damage: (mean DEL^m)^(1/m)), pitch travel, RMS torque rate, energy
and mean power; and the time at the actuator limits over the whole run
(:mod:`vswt_bringup.loads`, docs/loads.md). Plots: power
against wind (1-s averages, every run) and DEL bars.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import yaml

from vswt_common.config import ConfigError, find_config

from . import children

SET_KEYS = {'scenario', 'horizon', 'mean_speeds', 'seeds', 'variant', 'uncertainty',
            'controllers'}

#: Table columns: (key in the run's metrics, header, digits, how seeds are combined).
SET_COLUMNS = (
    ('rms_error_capped_reference_after_transient', 'RMS e t>T0 rad/s', 4, 'mean'),
    ('max_rotor_speed', 'max omega_r rad/s', 3, 'max'),
    ('max_electrical_power', 'max P_e MW', 2, 'max'),
    ('time_above_rated_power_s', 'P_e>rated s', 1, 'mean'),
    ('loads_after_transient.tower_base_del_Nm', 'tower DEL MN m', 3, 'del_tower'),
    ('loads_after_transient.shaft_del_Nm', 'shaft DEL MN m', 3, 'del_shaft'),
    ('loads_after_transient.pitch_travel_deg', 'pitch travel deg', 1, 'mean'),
    ('loads_after_transient.torque_rate_rms_Nm_per_s', 'RMS dTg/dt kN m/s', 2, 'mean'),
    ('loads_after_transient.energy_kWh', 'energy t>T0 kWh', 1, 'mean'),
    ('loads_after_transient.mean_power_W', 'mean P_e MW', 3, 'mean'),
    ('time_at_torque_limit_s', 'torque limit s', 1, 'mean'),
    ('time_at_max_pitch_s', 'pitch max s', 1, 'mean'),
)
_SCALE = {'max_electrical_power': 1e-6,
          'loads_after_transient.tower_base_del_Nm': 1e-6,
          'loads_after_transient.shaft_del_Nm': 1e-6,
          'loads_after_transient.torque_rate_rms_Nm_per_s': 1e-3,
          'loads_after_transient.mean_power_W': 1e-6}


def load_set(name: str) -> tuple[str, dict]:
    """``(path, content)`` of set ``name`` (a file path or a name in config/sets/)."""
    path = name if name.endswith(('.yaml', '.yml')) and os.path.exists(name) else None
    if path is None:
        try:
            path = find_config(os.path.join('sets', f'{name}.yaml'))
        except ConfigError:
            raise ConfigError(f'unknown scenario set {name!r}: no config/sets/{name}.yaml; '
                              f'choose one of: {", ".join(available_sets()) or "(none)"}'
                              ) from None
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f'{path}: cannot be read as YAML ({exc}); fix the file') from None
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: expected a mapping with {", ".join(sorted(SET_KEYS))}')
    unknown = sorted(set(data) - SET_KEYS)
    missing = sorted(SET_KEYS - set(data))
    if unknown or missing:
        raise ConfigError(f'{path}: ' + '; '.join(
            ([f'unknown key(s) {", ".join(unknown)}'] if unknown else [])
            + ([f'missing key(s) {", ".join(missing)}'] if missing else []))
            + f' (a set has {", ".join(sorted(SET_KEYS))})')
    _check_set(path, data)
    return path, data


def available_sets() -> list[str]:
    """Return the names of the run sets in config/sets (empty if none is found)."""
    try:
        folder = os.path.dirname(find_config(os.path.join('sets', 'turbulent.yaml')))
    except ConfigError:
        return []
    return sorted(f[:-5] for f in os.listdir(folder) if f.endswith('.yaml'))


def _check_set(path: str, data: dict) -> None:
    from vswt_common import schemas

    def numbers(key, kind):
        values = data[key]
        if not isinstance(values, list) or not values or not all(
                isinstance(v, kind) and not isinstance(v, bool) for v in values):
            raise ConfigError(f'{path}: {key} must be a non-empty list of '
                              f'{"numbers" if kind is not int else "integers"}')
        return values
    if any(v <= 0 for v in numbers('mean_speeds', (int, float))):
        raise ConfigError(f'{path}: mean_speeds must be > 0 [m/s]')
    if any(v < 0 for v in numbers('seeds', int)):
        raise ConfigError(f'{path}: seeds must be integers >= 0')
    if not isinstance(data['horizon'], (int, float)) or not data['horizon'] > 0:
        raise ConfigError(f'{path}: horizon must be a number > 0 [s]')
    if data['variant'] not in ('literal', 'corrected'):
        raise ConfigError(f'{path}: variant must be literal or corrected')
    if not isinstance(data['uncertainty'], bool):
        raise ConfigError(f'{path}: uncertainty must be true or false')
    ctrls = data['controllers']
    if not isinstance(ctrls, dict) or set(ctrls) != {'region2', 'region3'}:
        raise ConfigError(f'{path}: controllers must map region2 and region3 to lists')
    for region, names in ctrls.items():
        bad = [n for n in (names or []) if n not in schemas.CONTROLLERS]
        if not isinstance(names, list) or bad:
            raise ConfigError(f'{path}: controllers.{region}: unknown controller(s) '
                              f'{", ".join(map(str, bad)) or "(not a list)"}; choose from '
                              f'{", ".join(schemas.CONTROLLERS)}')


def region_of(mean_speed: float, turbine) -> int:
    """2 below the rated wind (lower end of the holdable range), else 3."""
    from vswt_plant.model import holdable_wind_range
    return 2 if mean_speed < holdable_wind_range(turbine)[0] else 3


def plan(data: dict, turbine):
    """Every case of the set, and the unavailable controllers with their reasons."""
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS

    from .compare import (
        REFERENCE_CONTROLLERS,
        REFERENCE_VARIANT,
        USER_CONTROLLERS,
        Case,
        controller_availability,
        variant_files,
    )
    unavailable: dict[str, str] = {}
    cases = []
    period = None
    for v in data['mean_speeds']:
        region = region_of(float(v), turbine)
        for seed in data['seeds']:
            for ctrl in list(data['controllers'][f'region{region}']) + [
                    u for u in USER_CONTROLLERS if u not in data['controllers'][f'region{region}']]:
                if ctrl not in unavailable:
                    ok, why = controller_availability(ctrl)
                    if not ok:
                        unavailable[ctrl] = why
                reference = ctrl in REFERENCE_CONTROLLERS
                c = Case(region, bool(data['uncertainty']),
                         REFERENCE_VARIANT if reference else data['variant'], ctrl,
                         period or 0.0, mean_speed=float(v), seed=int(seed))
                if ctrl in unavailable:
                    c.status, c.reason = 'not available', unavailable[ctrl]
                else:
                    nodes = [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                    c.files = variant_files(c.variant, nodes, region)
                cases.append(c)
    return cases, unavailable


def _get(metrics: dict, key: str):
    value = metrics
    for part in key.split('.'):
        if not isinstance(value, dict):
            return None
        value = value.get(part)
    return value


def summarise(cases, turbine) -> list[dict]:
    """One row per (mean speed, controller): every SET_COLUMNS figure over the seeds."""
    from .loads import SHAFT_WOHLER_EXPONENT, TOWER_WOHLER_EXPONENT
    exponents = {'del_tower': TOWER_WOHLER_EXPONENT, 'del_shaft': SHAFT_WOHLER_EXPONENT}
    groups: dict = {}
    for c in cases:
        groups.setdefault((c.mean_speed, c.controller), []).append(c)
    rows = []
    for (v, ctrl), group in sorted(groups.items(), key=lambda kv: kv[0][0]):
        done = [c for c in group if c.status == 'completed' and c.metrics]
        row = {'mean_speed': v, 'controller': ctrl, 'region': group[0].region,
               'seeds': [c.seed for c in group], 'completed': len(done), 'runs': len(group),
               'statuses': {c.seed: c.status for c in group}, 'values': {}}
        for key, _, _, how in SET_COLUMNS:
            vals = np.array([float(_get(c.metrics, key)) for c in done
                             if _get(c.metrics, key) is not None], dtype=float)
            vals = vals[np.isfinite(vals)]
            if not vals.size:
                value = float('nan')
            elif how == 'max':
                value = float(np.max(vals))
            elif how in exponents:
                m = exponents[how]
                value = float(np.mean(vals ** m) ** (1.0 / m))
            else:
                value = float(np.mean(vals))
            row['values'][key] = value
        rows.append(row)
    return rows


def _fmt(key, value, digits):
    if value is None or not math.isfinite(value):
        return '-'
    return f'{value * _SCALE.get(key, 1.0):.{digits}f}'


def table(rows, transient: float) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the run-set table."""
    head = ['V_hub m/s', 'region', 'controller', 'runs ok'] + [
        h.replace('T0', f'{transient:g}s') for _, h, _, _ in SET_COLUMNS]
    out = []
    for r in rows:
        out.append([f'{r["mean_speed"]:g}', str(r['region']), r['controller'],
                    f'{r["completed"]}/{r["runs"]}']
                   + [_fmt(k, r['values'][k], d) for k, _, d, _ in SET_COLUMNS])
    return head, out


def _plot_data(case) -> dict | None:
    """1-s averages of hub wind and electrical power (for the power curve)."""
    from vswt_common import topics
    if case.series is None:
        return None
    s = case.series[topics.PLANT_STATE]
    n = len(s.time)
    if n < 2:
        return None
    per = max(1, int(round(1.0 / float(np.median(np.diff(s.time))))))
    k = n // per
    wind = s['wind_speed'][:k * per].reshape(k, per).mean(axis=1)
    power = s['electrical_power'][:k * per].reshape(k, per).mean(axis=1)
    return {'wind': wind, 'power': power}


def make_set_plots(cases, rows, plot_dir: str, turbine) -> list[str]:
    """Write the run-set plots into ``plot_dir``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .compare import _COLORS
    os.makedirs(plot_dir, exist_ok=True)
    written = []
    ctrls = list(dict.fromkeys(r['controller'] for r in rows))
    fig, ax = plt.subplots(figsize=(8, 5))
    for ctrl in ctrls:
        pts = [c.plot for c in cases if c.controller == ctrl and c.status == 'completed'
               and getattr(c, 'plot', None)]
        if pts:
            ax.plot(np.concatenate([p['wind'] for p in pts]),
                    np.concatenate([p['power'] for p in pts]) / 1e6, '.', ms=2, alpha=0.5,
                    color=_COLORS.get(ctrl), label=ctrl.upper())
    ax.axhline(turbine.nominal_power / 1e6, color='k', ls=':', lw=0.8, label='P_e,nom')
    ax.set(xlabel='hub wind, 1-s mean [m/s]', ylabel='P_e, 1-s mean [MW]',
           title='Power against wind, every completed turbulent run')
    ax.legend(fontsize=8, markerscale=5)
    ax.grid(alpha=0.3)
    path = os.path.join(plot_dir, 'power_curve.png')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    speeds = sorted({r['mean_speed'] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    width = 0.8 / max(1, len(ctrls))
    for ax, key, title in ((axes[0], 'loads_after_transient.tower_base_del_Nm',
                            'tower-base fore-aft DEL'),
                           (axes[1], 'loads_after_transient.shaft_del_Nm', 'shaft torque DEL')):
        for i, ctrl in enumerate(ctrls):
            vals = []
            for v in speeds:
                match = [r for r in rows if r['mean_speed'] == v and r['controller'] == ctrl]
                vals.append(match[0]['values'][key] / 1e6 if match else float('nan'))
            ax.bar(np.arange(len(speeds)) + (i - (len(ctrls) - 1) / 2) * width, vals,
                   width, color=_COLORS.get(ctrl), label=ctrl.upper())
        ax.set_xticks(np.arange(len(speeds)), [f'{v:g} m/s' for v in speeds])
        ax.set(ylabel='DEL [MN m] (m = 4, 1 Hz, after the transient)', title=title)
        ax.grid(alpha=0.3, axis='y')
    axes[0].legend(fontsize=8)
    path = os.path.join(plot_dir, 'del_bars.png')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def run_set(args) -> int:
    """Run the ``--set`` branch of ``vswt compare``."""
    from vswt_common.turbine import load_turbine_parameters

    from .compare import (
        _execute,
        _md_table,
        _text_table,
        extra_params_files,
        output_dir,
        run_cases,
        scenario_period,
        start_cases,
        write_outputs,
    )
    set_path, data = load_set(args.set)
    scenario = find_config(data['scenario'])
    horizon = float(args.horizon if args.horizon_given else data['horizon'])
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    period = args.period if args.period is not None else scenario_period(scenario)
    extra = extra_params_files(args)
    out = output_dir(args, f'compare-{os.path.basename(set_path)[:-5]}')
    cases, unavailable = plan(data, turbine)
    if args.controllers is not None:
        wanted = {c.strip() for c in args.controllers.split(',') if c.strip()}
        known = {c.controller for c in cases}
        if not wanted or wanted - known:
            raise ConfigError(f'--controllers {args.controllers!r}: the set runs only '
                              f'{", ".join(sorted(known))}')
        cases = [c for c in cases if c.controller in wanted]
    for c in cases:
        c.period = period
    todo = start_cases(cases, out, unavailable, 'rows')
    print(f'vswt compare --set {args.set}: {len(todo)} runs, {args.jobs} at a time, horizon '
          f'{horizon:g} s, control period {period:g} s, mean speeds '
          f'{", ".join(f"{v:g}" for v in data["mean_speeds"])} m/s, seeds '
          f'{", ".join(map(str, data["seeds"]))}, '
          f'{"composed" if args.composed else "distributed"}, output {out}', flush=True)
    def keep_little(case):
        case.plot = _plot_data(case)
        case.series = None                      # keep memory flat over a long set

    def describe(case):
        m = case.metrics
        if not m:
            return ''
        return (f', RMS e t>{args.transient:g}s '
                f'{m.get("rms_error_capped_reference_after_transient", float("nan")):.4f}'
                f' rad/s, tower DEL t>{args.transient:g}s '
                f'{m["loads_after_transient"]["tower_base_del_Nm"] / 1e6:.3f} MN m')

    wall = run_cases(todo, args.jobs, lambda c, progress: _execute(
        c, scenario, horizon, extra, turbine, args.transient, progress, args.step_timeout,
        args.retries, args.composed), describe, before_print=keep_little)

    rows = summarise(cases, turbine)
    head, body = table(rows, args.transient)
    title = (f'Set {args.set}: {len(data["seeds"])} seeds x {horizon:g} s per mean speed, '
             f'IEC NTM from {data["scenario"]}, variant {data["variant"]} of the paper\'s laws, '
             f'uncertainty {"on" if data["uncertainty"] else "off"}')
    notes = [f'region: the paper\'s Region II laws below the rated wind '
             f'{_rated_wind(turbine):.2f} m/s, Region III laws above; ROSCO in every case',
             f'RMS e: omega_r - min(lambda_opt v / R, omega_rated); RMS e, DELs, pitch travel, '
             f'torque rate, energy and power over t > {args.transient:g} s (whole-run values '
             f'in compare.json); DELs combined over the seeds by damage, (mean DEL^m)^(1/m), '
             f'm = 4, 1 Hz equivalent cycles; other figures: mean over the seeds (max '
             f'omega_r: the largest); times at limits over the whole run']
    for c in cases:
        if c.status in ('stopped', 'failed'):
            notes.append(f'{c.label()}: {c.status}: {c.reason}')
    print()
    print(title)
    print(_text_table(head, body))
    for n in notes:
        print('  ' + n)
    plots = [] if args.no_plots or children.stop_requested() else make_set_plots(
        cases, rows, os.path.join(out, 'plots'), turbine)
    if plots:
        print(f'\n{len(plots)} plots in {os.path.join(out, "plots")}')
    report = {
        'settings': {'set': args.set, 'set_file': set_path, 'set_content': data,
                     'horizon_s': horizon, 'control_period_s': period,
                     'transient_s': args.transient, 'jobs': args.jobs,
                     'composed': args.composed, 'wall_time_s': wall,
                     'extra_params_files': extra,
                     'command': 'vswt ' + ' '.join(sys.argv[1:]) if sys.argv else ''},
        'not_available': unavailable,
        'table': rows,
        'runs': [{'mean_speed': c.mean_speed, 'seed': c.seed, 'region': c.region,
                  'controller': c.controller, 'variant': c.variant, 'status': c.status,
                  'exit_code': c.exit_code, 'reason': c.reason, 'run_dir': c.out,
                  'params_files': c.files + extra, 'wall_time_s': c.wall_time_s,
                  'metrics': c.metrics} for c in cases],
        'plots': plots,
    }
    md = ['# vswt compare --set ' + args.set, '', title + '; every number from the bags.', '',
          _md_table(head, body), ''] + [f'- {n}' for n in notes] + ['']
    return write_outputs(out, report, md, plots, wall, todo)


def _rated_wind(turbine) -> float:
    from vswt_plant.model import holdable_wind_range
    return holdable_wind_range(turbine)[0]

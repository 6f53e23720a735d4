"""``vswt compare --set NAME``: every controller on a set of scenarios, by tracking and loads.

The runs of a set; the table, its summary over the seeds and the plots are
:mod:`vswt_analysis.scenario_set` and :mod:`vswt_analysis.plots`.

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
(:mod:`vswt_analysis.loads`, docs/loads.md). Plots: power
against wind (1-s averages, every run) and DEL bars.
"""

from __future__ import annotations

import os
import sys

import yaml

from vswt_analysis.cases import Case
from vswt_analysis.plots import make_set_plots, plot_data
from vswt_analysis.scenario_set import rated_wind, region_of, summarise, table
from vswt_analysis.table2 import REFERENCE_CONTROLLERS, REFERENCE_VARIANT
from vswt_analysis.tables import md_table, text_table
from vswt_common.config import ConfigError, find_config

from . import children
from .compare import (
    USER_CONTROLLERS,
    controller_availability,
    execute,
    extra_params_files,
    output_dir,
    run_cases,
    scenario_period,
    start_cases,
    variant_files,
    write_outputs,
)

SET_KEYS = {'scenario', 'horizon', 'mean_speeds', 'seeds', 'variant', 'uncertainty',
            'controllers'}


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


def plan(data: dict, turbine):
    """Every case of the set, and the unavailable controllers with their reasons."""
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS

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


def run_set(args) -> int:
    """Run the ``--set`` branch of ``vswt compare``."""
    from vswt_common.turbine import load_turbine_parameters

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
        case.plot = plot_data(case)
        case.series = None                      # keep memory flat over a long set

    def describe(case):
        m = case.metrics
        if not m:
            return ''
        return (f', RMS e t>{args.transient:g}s '
                f'{m.get("rms_error_capped_reference_after_transient", float("nan")):.4f}'
                f' rad/s, tower DEL t>{args.transient:g}s '
                f'{m["loads_after_transient"]["tower_base_del_Nm"] / 1e6:.3f} MN m')

    wall = run_cases(todo, args.jobs, lambda c, progress: execute(
        c, scenario, horizon, extra, turbine, args.transient, progress, args.step_timeout,
        args.retries, args.composed), describe, before_print=keep_little)

    rows = summarise(cases, turbine)
    head, body = table(rows, args.transient)
    title = (f'Set {args.set}: {len(data["seeds"])} seeds x {horizon:g} s per mean speed, '
             f'IEC NTM from {data["scenario"]}, variant {data["variant"]} of the paper\'s laws, '
             f'uncertainty {"on" if data["uncertainty"] else "off"}')
    notes = [f'region: the paper\'s Region II laws below the rated wind '
             f'{rated_wind(turbine):.2f} m/s, Region III laws above; ROSCO in every case',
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
    print(text_table(head, body))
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
          md_table(head, body), ''] + [f'- {n}' for n in notes] + ['']
    return write_outputs(out, report, md, plots, wall, todo)


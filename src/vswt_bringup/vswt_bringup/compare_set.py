"""``vswt compare --set NAME``: a campaign file's cases on the campaign engine, as a set table.

A scenario set is a campaign file (``config/campaigns/<name>.yaml``, e.g. ``turbulent``;
:mod:`vswt_bringup.campaign`): a base scenario, the mean wind speeds and the seeds of its
turbulence (``seeds: [1, 2, 3]``, or ``seeds_per_speed`` derived from the campaign
``seed``), the horizon, the parameter variant of the paper's laws, the controllers of each
region (built-in names, or ``{name: mine, cmd: "..."}``) and the control-side winds
(``wind_measurements``). The paper's laws are single-region: a mean speed below the rated
wind (eq. (3) at the rated speed and minimum pitch gives the rated torque: the lower end of
:func:`vswt_plant.model.holdable_wind_range`) runs the Region II laws, the others the
Region III laws.

The set's cases are expanded (:func:`vswt_bringup.campaign.expand`) and run by the engine
of ``vswt campaign`` (:func:`vswt_bringup.campaign.execute_campaign`): a Dask
``LocalCluster`` of ``--jobs`` single-threaded workers (or ``--scheduler``), each case a
child ``vswt run`` (``--composed``: all its nodes in one process, same bags) in its own
ROS domain and directory, with the campaign's progress lines, failure rows, ``--resume``
and Ctrl-C. Every number comes from the run's bag. The table
(:mod:`vswt_analysis.scenario_set`) gives, per mean speed and column (a controller, or
``controller/wind`` with several control-side winds), over the seeds: the rotor speed
error against min(lambda_opt v / R, rated) after the start-up transient, the largest
rotor speed, and after the transient too: the tower-base and shaft DELs (seeds combined
by damage: (mean DEL^m)^(1/m)), pitch travel, RMS torque rate, energy and mean power; and
the time at the actuator limits over the whole run (:mod:`vswt_analysis.loads`,
docs/loads.md). Plots: power against wind (1-s averages, every run) and DEL bars. The
campaign's own tables (``results/*.csv``, ``summary.md``: AEP and lifetime DELs) are
written beside them.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from vswt_analysis.campaign_report import label_of, write_report
from vswt_analysis.cases import Case
from vswt_analysis.plots import make_set_plots
from vswt_analysis.scenario_set import rated_wind, seed_table, summarise, table, wind_table
from vswt_analysis.tables import md_table, text_table
from vswt_common.config import ConfigError, find_config

from . import children
from .campaign import execute_campaign, expand, load_campaign, resolve_command
from .compare import USER_CONTROLLERS, extra_params_files, write_outputs

#: The command's name in its progress lines.
COMMAND = 'vswt compare --set'


def load_set(name: str):
    """Return the checked campaign of set ``name`` (a path, or a name in config/campaigns/)."""
    return load_campaign(name, what='scenario set')


def _apply_options(campaign, args) -> None:
    """Put the command line's choices into the campaign (they win over the file's)."""
    from .commands.campaign import select, wind_measurement_arg
    d = campaign.data
    if args.horizon_given:
        d['horizon'] = float(args.horizon)
    if args.period is not None:
        d['control_period'] = float(args.period)
    if getattr(args, 'transient', None) is not None:
        d['transient'] = float(args.transient)
    if not 0.0 <= d['transient'] < d['horizon']:
        raise ConfigError(f'transient {d["transient"]:g} s must be in [0, horizon = '
                          f'{d["horizon"]:g} s); give a shorter --transient or a longer '
                          f'--horizon')
    if getattr(args, 'step_timeout', None) is not None:
        d['step_timeout'] = float(args.step_timeout)
    if getattr(args, 'retries', None) is not None:
        d['retries'] = int(args.retries)
    modes = wind_measurement_arg(getattr(args, 'wind_measurement', None))
    select(campaign, getattr(args, 'seeds', None), modes)
    for name, cmd in USER_CONTROLLERS.items():      # --controller-cmd: a column everywhere
        campaign.commands[name] = resolve_command(name, cmd, '--controller-cmd')
        for names in campaign.controllers.values():
            if name not in names:
                names.append(name)


def _case_objects(cases: list, results: dict, out: str) -> list[Case]:
    """Every case as a :class:`Case` of the set table, with its stored result."""
    found = []
    for c in cases:
        r = results.get(c['id']) or {}
        case = Case(c['region'], c['uncertainty'], c['variant'], c['controller'],
                    c['control_period'], files=list(c['params_files']),
                    mean_speed=c['mean_speed'], seed=c['seed'],
                    controller_cmd=c.get('controller_cmd'),
                    wind_measurement=c.get('wind_measurement'), column=label_of(c))
        case.status = r.get('status', 'not run')
        case.exit_code = r.get('exit_code')
        case.reason = r.get('reason', '') or ''
        case.metrics = r.get('metrics') or {}
        case.wall_time_s = r.get('wall_time_s') or 0.0
        case.out = os.path.join(out, r.get('run_dir') or os.path.join(c['dir'], 'run'))
        plot = r.get('plot')
        case.plot = None if not plot else {k: np.asarray(v, dtype=float)
                                           for k, v in plot.items()}
        found.append(case)
    return found


def run_set(args) -> int:
    """Run the ``--set`` branch of ``vswt compare`` on the campaign engine."""
    from vswt_common.turbine import load_turbine_parameters

    campaign = load_set(args.set)
    _apply_options(campaign, args)
    d = campaign.data
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    extra = extra_params_files(args)
    cases = expand(campaign, turbine, extra_files=extra, composed=bool(args.composed),
                   engine=args.engine)
    if args.controllers is not None:
        wanted = {c.strip() for c in args.controllers.split(',') if c.strip()}
        known = {c['controller'] for c in cases} | {label_of(c) for c in cases}
        if not wanted or wanted - known:
            raise ConfigError(f'--controllers {args.controllers!r}: the set runs only '
                              f'{", ".join(sorted(known))}')
        cases = [c for c in cases if c['controller'] in wanted or label_of(c) in wanted]
    out = args.out or os.path.join('runs', f'compare-{campaign.name}-'
                                           f'{time.strftime("%Y%m%d-%H%M%S")}')
    modes = list(dict.fromkeys(c['wind_measurement'] for c in cases))
    n_seeds = len(d['seeds']) if d['seeds'] is not None else d['seeds_per_speed']
    period = cases[0]['control_period']
    print(f'{COMMAND} {args.set}: horizon {d["horizon"]:g} s, control period {period:g} s, '
          f'mean speeds {", ".join(f"{v:g}" for v in d["mean_speeds"])} m/s, '
          f'{n_seeds} seeds per speed, control-side wind {", ".join(modes)}, '
          + ('core engine' if cases and cases[0].get('engine') == 'core' else
             'composed' if args.composed else 'distributed'), flush=True)
    done = execute_campaign(
        campaign.name, cases, out, scheduler=getattr(args, 'scheduler', None),
        workers=args.jobs, connect_timeout_s=getattr(args, 'connect_timeout', 10.0),
        resume=bool(getattr(args, 'resume', False)), bags=getattr(args, 'bags', 'all'),
        retries=d['retries'], stop_grace_s=60.0, command=COMMAND,
        manifest_extra={'name': campaign.name, 'file': campaign.path, 'campaign': d,
                        'scenario': campaign.scenario, 'set': args.set})
    if done.stopped:
        return children.stop_exit_code()
    results, wall = done.results, done.wall_s
    objs = _case_objects(cases, results, out)
    rows = summarise(objs, turbine)
    head, body = table(rows, d['transient'])
    title = (f'Set {args.set}: {n_seeds} seeds x {d["horizon"]:g} s per mean speed, '
             f'IEC NTM category {d["turbulence_class"]} from '
             f'{os.path.relpath(campaign.scenario)}, variant {d["variant"]} of the paper\'s '
             f'laws, uncertainty {"on" if d["uncertainty"] else "off"}, control-side wind '
             f'{", ".join(modes)}' + (' (true: an idealisation)' if 'true' in modes else ''))
    notes = [f'region: the paper\'s Region II laws below the rated wind '
             f'{rated_wind(turbine):.2f} m/s, Region III laws above; ROSCO in every case',
             f'RMS e: omega_r - min(lambda_opt v / R, omega_rated); RMS e, DELs, pitch travel, '
             f'torque rate, energy and power over t > {d["transient"]:g} s (whole-run values '
             f'in compare.json); DELs combined over the seeds by damage, (mean DEL^m)^(1/m), '
             f'm = 4, 1 Hz equivalent cycles; other figures: mean over the seeds (max '
             f'omega_r: the largest); times at limits over the whole run',
             'AEP and lifetime DELs of these cases: summary.md and results/*.csv']
    if len(modes) > 1:
        notes.append('a column per controller and control-side wind: CONTROLLER/wind '
                     '(docs/wind_measurement.md)')
    for c in objs:
        if c.status in ('stopped', 'failed'):
            notes.append(f'{c.label()}: {c.status}: {c.reason}')
    print()
    print(title)
    print(text_table(head, body))
    for n in notes:
        print('  ' + n)
    by_wind = []
    if len(modes) > 1:
        whead, wbody = wind_table(objs, modes, d['transient'])
        shead, sbody = seed_table(objs, modes)
        wind_note = (f'every error against the reference of the true wind; each figure '
                     f'under {", ".join(modes)} side by side, seeds combined as above')
        seed_note = (f'RMS e t>{d["transient"]:g}s rad/s of every run: does a difference '
                     f'between the winds hold seed by seed?')
        print(f'\nBy control-side wind ({wind_note})')
        print(text_table(whead, wbody))
        print(f'\nSeed by seed ({seed_note})')
        print(text_table(shead, sbody))
        by_wind = ['', '## By control-side wind', '', wind_note + '.', '',
                   md_table(whead, wbody), '', '## Seed by seed', '', seed_note, '',
                   md_table(shead, sbody), '']
    write_report(out, done.manifest, results, plots=False, wall_time_s=wall)
    plots = [] if args.no_plots else make_set_plots(objs, rows, os.path.join(out, 'plots'),
                                                    turbine)
    if plots:
        print(f'\n{len(plots)} plots in {os.path.join(out, "plots")}')
    report = {
        'settings': {'set': args.set, 'set_file': campaign.path, 'set_content': d,
                     'horizon_s': d['horizon'], 'control_period_s': period,
                     'transient_s': d['transient'], 'jobs': args.jobs,
                     'scheduler': getattr(args, 'scheduler', None),
                     'composed': bool(args.composed),
                     'engine': args.engine, 'wall_time_s': wall,
                     'wind_measurements': modes, 'extra_params_files': extra,
                     'command': 'vswt ' + ' '.join(sys.argv[1:]) if sys.argv else ''},
        'not_available': {},
        'table': rows,
        'runs': [{'id': c['id'], 'mean_speed': c['mean_speed'], 'seed': c['seed'],
                  'region': c['region'], 'controller': c['controller'],
                  'controller_cmd': c.get('controller_cmd'),
                  'wind_measurement': c['wind_measurement'], 'column': o.column,
                  'variant': c['variant'], 'status': o.status, 'exit_code': o.exit_code,
                  'reason': o.reason, 'run_dir': o.out, 'params_files': c['params_files'],
                  'wall_time_s': o.wall_time_s, 'metrics': o.metrics}
                 for c, o in zip(cases, objs)],
        'plots': plots,
    }
    md = ['# vswt compare --set ' + str(args.set), '', title + '; every number from the bags.',
          '', md_table(head, body), ''] + [f'- {n}' for n in notes] + [''] + by_wind
    return write_outputs(out, report, md, plots, wall, objs)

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
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from vswt_analysis.campaign_report import write_report
from vswt_analysis.cases import Case
from vswt_analysis.plots import make_set_plots
from vswt_analysis.scenario_set import rated_wind, seed_table, summarise, table, wind_table
from vswt_analysis.tables import md_table, text_table
from vswt_common.config import ConfigError, find_config

from . import children
from .campaign import (
    CaseResult,
    CaseSpec,
    EngineOptions,
    execute_campaign,
    expand,
    load_campaign,
    resolve_command,
    select,
)
from .compare import extra_params_files, write_outputs

#: The command's name in its progress lines.
COMMAND = 'vswt compare --set'


@dataclass(frozen=True)
class SetOptions:
    """What ``vswt compare --set`` runs, built by :mod:`vswt_bringup.commands.compare`.

    None (``horizon``, ``period``, ``transient``, ``step_timeout``, ``retries``,
    ``wind_measurements``, ``seeds``) keeps the set file's value. ``controllers`` is the
    ``--controllers`` text (a comma-separated subset), ``user_controllers`` the
    ``--controller-cmd`` names and commands (a column in every region), ``params`` the
    ``--params`` files, ``jobs`` the local Dask workers.
    """

    set: str
    horizon: float | None = None                # [s]
    period: float | None = None                 # [s]
    transient: float | None = None              # [s]
    step_timeout: float | None = None           # [s]
    retries: int | None = None
    wind_measurements: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    controllers: str | None = None
    user_controllers: Mapping[str, str] = field(default_factory=dict)
    params: tuple[str, ...] = ()
    composed: bool = False
    engine: str = 'graph'
    jobs: int = 2
    scheduler: str | None = None
    connect_timeout_s: float = 10.0
    resume: bool = False
    bags: str = 'all'
    out: str | None = None
    plots: bool = True


def load_set(name: str):
    """Return the checked campaign of set ``name`` (a path, or a name in config/campaigns/)."""
    return load_campaign(name, what='scenario set')


def _apply_options(campaign, o: SetOptions) -> None:
    """Put the command line's choices into the campaign (they win over the file's)."""
    d = campaign.data
    if o.horizon is not None:
        d['horizon'] = float(o.horizon)
    if o.period is not None:
        d['control_period'] = float(o.period)
    if o.transient is not None:
        d['transient'] = float(o.transient)
    if not 0.0 <= d['transient'] < d['horizon']:
        raise ConfigError(f'transient {d["transient"]:g} s must be in [0, horizon = '
                          f'{d["horizon"]:g} s); give a shorter --transient or a longer '
                          f'--horizon')
    if o.step_timeout is not None:
        d['step_timeout'] = float(o.step_timeout)
    if o.retries is not None:
        d['retries'] = int(o.retries)
    select(campaign, o.seeds, None if o.wind_measurements is None else
           list(o.wind_measurements))
    for name, cmd in o.user_controllers.items():    # --controller-cmd: a column everywhere
        campaign.commands[name] = resolve_command(name, cmd, '--controller-cmd')
        for names in campaign.controllers.values():
            if name not in names:
                names.append(name)


def _case_objects(cases: list[CaseSpec], results: dict[str, CaseResult],
                  out: str) -> list[Case]:
    """Every case as a :class:`Case` of the set table, with its stored result."""
    found = []
    for c in cases:
        r = results.get(c.id) or CaseResult(c.id, c.dir, 'not run')
        case = Case(c.region, c.uncertainty, c.variant, c.controller, c.control_period,
                    files=list(c.params_files), mean_speed=c.mean_speed, seed=c.seed,
                    controller_cmd=c.controller_cmd, wind_measurement=c.wind_measurement,
                    column=c.label or c.controller)
        case.status = r.status
        case.exit_code = r.exit_code
        case.reason = r.reason
        case.metrics = r.metrics
        case.wall_time_s = r.wall_time_s
        case.out = os.path.join(out, r.run_dir or os.path.join(c.dir, 'run'))
        case.plot = None if not r.plot else {k: np.asarray(v, dtype=float)
                                             for k, v in r.plot.items()}
        found.append(case)
    return found


def run_set(o: SetOptions) -> int:
    """Run the ``--set`` branch of ``vswt compare`` on the campaign engine."""
    from vswt_common.turbine import load_turbine_parameters

    campaign = load_set(o.set)
    _apply_options(campaign, o)
    d = campaign.data
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    extra = extra_params_files(o.params)
    cases = expand(campaign, turbine, extra_files=extra, composed=o.composed,
                   engine=o.engine)
    if o.controllers is not None:
        wanted = {c.strip() for c in o.controllers.split(',') if c.strip()}
        known = {c.controller for c in cases} | {c.label for c in cases}
        if not wanted or wanted - known:
            raise ConfigError(f'--controllers {o.controllers!r}: the set runs only '
                              f'{", ".join(sorted(known))}')
        cases = [c for c in cases if c.controller in wanted or c.label in wanted]
    out = o.out or os.path.join('runs', f'compare-{campaign.name}-'
                                           f'{time.strftime("%Y%m%d-%H%M%S")}')
    modes = list(dict.fromkeys(c.wind_measurement for c in cases))
    n_seeds = len(d['seeds']) if d['seeds'] is not None else d['seeds_per_speed']
    period = cases[0].control_period
    print(f'{COMMAND} {o.set}: horizon {d["horizon"]:g} s, control period {period:g} s, '
          f'mean speeds {", ".join(f"{v:g}" for v in d["mean_speeds"])} m/s, '
          f'{n_seeds} seeds per speed, control-side wind {", ".join(modes)}, '
          + ('core engine' if cases and cases[0].engine == 'core' else
             'composed' if o.composed else 'distributed'), flush=True)
    engine = EngineOptions(workers=o.jobs, scheduler=o.scheduler,
                           connect_timeout_s=o.connect_timeout_s, resume=o.resume,
                           bags=o.bags, retries=d['retries'], stop_grace_s=60.0,
                           command=COMMAND)
    done = execute_campaign(
        campaign.name, cases, out, engine,
        manifest_extra={'name': campaign.name, 'file': campaign.path, 'campaign': d,
                        'scenario': campaign.scenario, 'set': o.set})
    if done.stopped:
        return children.stop_exit_code()
    cases, results, wall = done.cases, done.results, done.wall_s
    objs = _case_objects(cases, results, out)
    rows = summarise(objs, turbine)
    head, body = table(rows, d['transient'])
    title = (f'Set {o.set}: {n_seeds} seeds x {d["horizon"]:g} s per mean speed, '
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
    write_report(out, done.manifest, done.result_dicts(), plots=False, wall_time_s=wall)
    plots = [] if not o.plots else make_set_plots(objs, rows, os.path.join(out, 'plots'),
                                                    turbine)
    if plots:
        print(f'\n{len(plots)} plots in {os.path.join(out, "plots")}')
    report = {
        'settings': {'set': o.set, 'set_file': campaign.path, 'set_content': d,
                     'horizon_s': d['horizon'], 'control_period_s': period,
                     'transient_s': d['transient'], 'jobs': o.jobs,
                     'scheduler': o.scheduler, 'composed': o.composed,
                     'engine': o.engine, 'wall_time_s': wall,
                     'wind_measurements': modes, 'extra_params_files': extra,
                     'command': 'vswt ' + ' '.join(sys.argv[1:]) if sys.argv else ''},
        'not_available': {},
        'table': rows,
        'runs': [{'id': c.id, 'mean_speed': c.mean_speed, 'seed': c.seed,
                  'region': c.region, 'controller': c.controller,
                  'controller_cmd': c.controller_cmd,
                  'wind_measurement': c.wind_measurement, 'column': r.column,
                  'variant': c.variant, 'status': r.status, 'exit_code': r.exit_code,
                  'reason': r.reason, 'run_dir': r.out, 'params_files': list(c.params_files),
                  'wall_time_s': r.wall_time_s, 'metrics': r.metrics}
                 for c, r in zip(cases, objs, strict=False)],
        'plots': plots,
    }
    md = ['# vswt compare --set ' + str(o.set), '', title + '; every number from the bags.',
          '', md_table(head, body), ''] + [f'- {n}' for n in notes] + [''] + by_wind
    return write_outputs(out, report, md, plots, wall, objs)

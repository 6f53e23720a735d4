"""``vswt compare``: Table 2 of the paper (or a scenario set) through the node graph.

The command line: options, checks, the printed tables and compare.json/compare.md. The runs
are started by :mod:`vswt_bringup.compare` (Table 2) and :mod:`vswt_bringup.compare_set`
(``--set NAME``: a campaign file on the campaign engine); every number is
:mod:`vswt_analysis.table2` from the bags.
"""

from __future__ import annotations

import os
import sys

from vswt_analysis.plots import make_plots
from vswt_analysis.table2 import (
    CONVERGENCE_TOLERANCE,
    PAPER_TABLE2,
    REFERENCE_CONTROLLERS,
    VARIANTS,
    convergence_rows,
    details_rows,
    format_table2,
    loads_rows,
    paper_rms,
    table2_markdown,
)
from vswt_analysis.tables import md_table, text_table
from vswt_common.config import ConfigError
from vswt_plant.model import holdable_wind_range

from .. import children
from ..campaign_file import check_seeds, wind_measurement_arg
from ..compare import (
    DEFAULT_HORIZON,
    CompareOptions,
    execute,
    extra_params_files,
    output_dir,
    parse_user_controllers,
    plan_cases,
    region_controllers,
    run_cases,
    scenario_period,
    start_cases,
    write_outputs,
)


def _choice_list(text: str, allowed: tuple, what: str) -> list:
    items = [t.strip() for t in text.split(',') if t.strip()]
    bad = [t for t in items if t not in allowed]
    if bad or not items:
        raise ConfigError(f'--{what} {text!r}: unknown {", ".join(bad) or "(empty)"}; '
                          f'choose from {", ".join(allowed)}')
    return items


def register(subparsers) -> None:
    """Add the ``compare`` subcommand."""
    p = subparsers.add_parser(
        'compare', help="the paper's Table 2 with ROSCO beside it, or a scenario set "
                        "(--set turbulent), from the bags",
        description='Run every controller of each region through the distributed graph, '
                    'with the paper\'s printed parameters ("literal") and the documented '
                    'corrections ("corrected"), and ROSCO, and print Table 2, the capped-'
                    'reference errors and the loads from the bags; or, with --set NAME, '
                    'every controller of a scenario set (a campaign file, '
                    'config/campaigns/NAME.yaml) on the campaign engine.')
    p.add_argument('--region', choices=('2', '3', 'both'), default='both')
    p.add_argument('--uncertainty', choices=('on', 'off', 'both'), default='both')
    p.add_argument('--variant', choices=('literal', 'corrected', 'both'), default='both')
    p.add_argument('--controllers', default=None,
                   help='comma-separated subset, e.g. swtc,qft (default: every controller '
                        'of the region)')
    p.add_argument('--controller-cmd', action='append', default=[], metavar='NAME="CMD"',
                   help='also run your own controller node, started by CMD (see vswt run '
                        '--controller-cmd), as column NAME; repeatable')
    p.add_argument('--controller', default=None, choices=('external',),
                   help='"external": also a column EXTERNAL, whose runs start everything but '
                        'the controller and wait for a node publishing /command that you '
                        'start yourself (each run prints its ROS_DOMAIN_ID; see vswt run '
                        '--controller external)')
    p.add_argument('--set', default=None, metavar='NAME',
                   help='run a scenario set instead of Table 2: a campaign file, '
                        'config/campaigns/NAME.yaml or a path, e.g. turbulent (every '
                        'controller x mean speed x seed on the campaign engine, tracking '
                        'and loads; docs/campaigns.md)')
    p.add_argument('--horizon', type=float, default=None,
                   help='simulated seconds per run (default 100, the paper does not say; '
                        'with --set: the set\'s)')
    p.add_argument('--period', type=float, default=None,
                   help='control period [s] (default: the scenario\'s, 0.01)')
    p.add_argument('--convergence', action='store_true',
                   help='also run every case at half the period and report the RMS change')
    p.add_argument('--jobs', '--workers', type=int, default=2, dest='jobs',
                   help='runs in parallel (default 2); with --set: the local Dask workers')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='with --set: run the cases on an existing Dask scheduler, e.g. '
                        'tcp://head:8786 (docs/campaigns.md)')
    p.add_argument('--resume', action='store_true',
                   help='with --set: complete the set of --out DIR, running only the cases '
                        'without a result or whose result failed')
    p.add_argument('--bags', choices=('all', 'failed', 'none'), default='all',
                   help='with --set: bags kept (all, default; failed: only of cases not '
                        'completed; none)')
    p.add_argument('--transient', type=float, default=None,
                   help='start-up transient excluded from the second table [s] (default 10; '
                        'with --set: the file\'s transient)')
    p.add_argument('--step-timeout', type=float, default=None,
                   help='wall seconds a node may take for one step before a run is aborted '
                        '(default 120: a batch of parallel runs on a loaded machine)')
    p.add_argument('--retries', type=int, default=None,
                   help='runs stopped by a step or discovery timeout are run again up to '
                        'this many times (default 1)')
    p.add_argument('--params', action='append', default=[], metavar='FILE',
                   help='extra parameter file for every run, after the variant files '
                        '(repeatable)')
    p.add_argument('--out', default=None,
                   help='directory to create (default: runs/compare-<time>)')
    p.add_argument('--composed', action='store_true',
                   help='each run\'s nodes in one process (same bags, less wall time)')
    p.add_argument('--engine', choices=('graph', 'core'), default='graph',
                   help='graph (default): each run through the node graph; core: in the '
                        'ROS-free core engine, the same numbers bit for bit, no bags '
                        '(docs/engine.md)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    p.add_argument('--wind-measurement', nargs='+', default=None, metavar='MODE',
                   help="control-side winds (true, anemometer, estimator; default: the "
                        "scenario's, with --set the file's wind_measurements): every run is "
                        'made once per value, one column per controller and wind, '
                        'CONTROLLER/wind, when there are several (docs/wind_measurement.md)')
    p.add_argument('--seeds', nargs='+', type=int, default=None, metavar='SEED',
                   help="with --set: the turbulence seeds of every speed instead of the "
                        "file's (docs/campaigns.md)")
    p.set_defaults(func=_cmd_compare)


def _check_run_options(args) -> None:
    if args.step_timeout is not None and not args.step_timeout > 0.0:
        raise ConfigError(f'--step-timeout {args.step_timeout:g} must be > 0 [s]')
    if args.retries is not None and args.retries < 0:
        raise ConfigError(f'--retries {args.retries} must be >= 0')
    if args.jobs < 1:
        raise ConfigError(f'--jobs {args.jobs} must be >= 1')
    if args.period is not None and not 0.0 < args.period <= 1.0:
        raise ConfigError(f'--period {args.period:g} must be in (0, 1] [s]')


def _cmd_compare(args) -> int:
    from vswt_common.turbine import load_turbine_parameters

    from ..launch import find_config

    external = getattr(args, 'controller', None) == 'external'
    modes = wind_measurement_arg(getattr(args, 'wind_measurement', None))
    args.horizon_given = args.horizon is not None
    if args.horizon_given and not args.horizon > 0.0:
        raise ConfigError(f'--horizon {args.horizon:g} must be > 0 [s]')
    if args.set is None:
        for name in ('scheduler', 'resume', 'seeds'):
            if getattr(args, name, None):
                raise ConfigError(f'--{name} applies to --set only (the campaign engine)')
    if args.set is not None:
        for name, value, default in (('region', args.region, 'both'),
                                     ('uncertainty', args.uncertainty, 'both'),
                                     ('variant', args.variant, 'both')):
            if value != default:
                raise ConfigError(f'--{name} does not apply to --set (the set file names '
                                  f'its regions, uncertainty and variant)')
        if args.convergence:
            raise ConfigError('--convergence does not apply to --set')
        if external:
            raise ConfigError('--controller external does not apply to --set (a set runs '
                              'on workers, nobody starts your node there); give '
                              '--controller-cmd NAME="CMD" or {name: NAME, cmd: CMD} in the '
                              'set file')
        _check_run_options(args)
        check_seeds(getattr(args, 'seeds', None))
        from ..compare_set import run_set
        return run_set(_set_options(args, modes))
    if external and args.composed:
        raise ConfigError('--controller external runs through the distributed graph: drop '
                          '--composed (your node joins the run over DDS)')
    user = parse_user_controllers(getattr(args, 'controller_cmd', ()))
    columns = region_controllers(user, external)
    if not args.horizon_given:
        args.horizon = DEFAULT_HORIZON
    transient = 10.0 if args.transient is None else args.transient
    step_timeout = 120.0 if args.step_timeout is None else args.step_timeout
    retries = 1 if args.retries is None else args.retries
    regions = [2, 3] if args.region == 'both' else [int(args.region)]
    uncertainties = {'on': [True], 'off': [False], 'both': [True, False]}[args.uncertainty]
    variants = list(VARIANTS) if args.variant == 'both' else [args.variant]
    allowed = tuple(dict.fromkeys(c for r in regions for c in columns[r]))
    controllers = None if args.controllers is None else \
        _choice_list(args.controllers, allowed, 'controllers')
    _check_run_options(args)
    scenarios = {r: find_config(f'scenarios/region{r}.yaml') for r in regions}
    period = args.period if args.period is not None else scenario_period(scenarios[regions[0]])
    if not 0.0 < period <= 1.0:
        raise ConfigError(f'--period {period:g} must be in (0, 1] [s]')
    extra = extra_params_files(args.params)
    out = output_dir(args.out, 'compare')
    turbine = load_turbine_parameters(find_config('turbine.yaml'))

    cases, unavailable = plan_cases(CompareOptions(
        regions=tuple(regions), uncertainties=tuple(uncertainties), variants=tuple(variants),
        period=period, columns=columns, user_controllers=user,
        controllers=None if controllers is None else tuple(controllers),
        convergence=bool(args.convergence), modes=None if modes is None else tuple(modes)))
    todo = start_cases(cases, out, unavailable, 'cells')
    print(f'vswt compare: {len(todo)} runs, {args.jobs} at a time, horizon {args.horizon:g} s, '
          f'control period {period:g} s' + (f' (and {period / 2:g} s)' if args.convergence
                                             else '')
          + (f', control-side wind {", ".join(modes)}' if modes else '')
          + f', output {out}', flush=True)
    def describe(case):
        if not case.metrics:
            return ''
        return (f', {case.metrics["horizon_s"]:g} s simulated, RMS '
                f'{case.metrics["rms_tracking_error"]:.4f} rad/s')

    wall = run_cases(todo, args.jobs, lambda c, progress: execute(
        c, scenarios[c.region], args.horizon, extra, turbine, transient, progress,
        step_timeout, retries, args.composed, engine=args.engine), describe)

    text = format_table2(cases, regions, uncertainties, variants, args.horizon, period, modes,
                         columns)
    notes = []
    if any(c.status == 'not available' for c in cases):
        notes.append('n/a: controller not available here: ' + '; '.join(
            f'{k.upper()}: {v}' for k, v in unavailable.items()))
    if any(c.status in ('stopped', 'failed') for c in cases if not c.half):
        notes.append('stop@Ns: a node stopped the run with a fault at N s (e.g. the plant '
                     'on an overspeed); FAILED: the run did not complete (reason below)')
    for c in cases:
        if not c.half and c.status in ('stopped', 'failed'):
            notes.append(f'{c.label()}: {c.status}: {c.reason}')
    if 3 in regions:
        lo, hi = holdable_wind_range(turbine)
        notes.append(f'Region III: the rated torque is reachable at {turbine.rated_rotor_speed:g}'
                     f' rad/s within {turbine.min_pitch_deg:g}-{turbine.max_pitch_deg:g} deg '
                     f'only for winds {lo:.2f}-{hi:.2f} m/s; "holdable" columns below split '
                     f'the error by that range')
    if any(c.controller in REFERENCE_CONTROLLERS for c in cases):
        notes.append('ROSCO: NREL\'s reference controller (not in the paper), tuned for this '
                     'plant by vswt rosco-tune; one run per case, shown in every variant row. '
                     'It holds the rated speed where the paper\'s Region II reference '
                     'lambda_opt v / R exceeds it (v > 8.4 m/s): "RMS vs min(ref,rated)" below '
                     'scores every controller against that capped reference')
    if modes and len(modes) > 1:
        notes.append('a column per controller and control-side wind: CONTROLLER/wind'
                     + (' ("true": an idealisation, the true wind)' if 'true' in modes
                        else ''))
    head, rows = details_rows(cases, transient)
    lhead, lrows = loads_rows(cases, transient)
    conv = convergence_rows(cases) if args.convergence else None

    print()
    print(text)
    for n in notes:
        print('  ' + n)
    print()
    print(f'Per run (t > {transient:g} s excludes the start-up transient; times at the '
          f'actuator limits in s):')
    print(text_table(head, rows))
    print()
    print('Loads and actuators (whole run; docs/loads.md): tower-base fore-aft moment K_t xi H '
          'and shaft torque DELs (m = 4, 1 Hz equivalent cycles), pitch travel, RMS of dT_g/dt, '
          'energy, mean power')
    print(text_table(lhead, lrows))
    if conv is not None:
        print()
        print(f'Control period convergence: RMS at T = {period:g} s and T/2 = {period / 2:g} s '
              f'(converged if each changes by < {100 * CONVERGENCE_TOLERANCE:g} %)')
        print(text_table(*conv))

    plots = []
    if not args.no_plots and not children.stop_requested():
        plots = make_plots(cases, os.path.join(out, 'plots'), turbine, columns)
        print(f'\n{len(plots)} plots in {os.path.join(out, "plots")}')

    settings = {'regions': regions, 'uncertainty': uncertainties, 'variants': variants,
                'controllers': controllers, 'horizon_s': args.horizon, 'control_period_s': period,
                'convergence': args.convergence, 'jobs': args.jobs, 'transient_s': transient,
                'composed': args.composed, 'engine': args.engine,
                'wind_measurements': modes or ['scenario'],
                'step_timeout_s': step_timeout, 'retries': retries,
                'extra_params_files': extra, 'wall_time_s': wall,
                'command': 'vswt ' + ' '.join(sys.argv[1:]) if sys.argv else ''}
    report = {
        'settings': settings,
        'paper_table2': {f'region{r}_{"with" if u else "without"}_uncertainty': v
                         for (r, u), v in PAPER_TABLE2.items()},
        'not_available': unavailable,
        'runs': [{'region': c.region, 'controller': c.controller, 'column': c.column,
                  'wind_measurement': c.wind_measurement or 'scenario',
                  'uncertainty': c.uncertainty,
                  'variant': c.variant, 'control_period_s': c.period, 'half_period': c.half,
                  'status': c.status, 'exit_code': c.exit_code, 'reason': c.reason,
                  'run_dir': c.out, 'bag': os.path.join(c.out, 'bag') if c.out else '',
                  'params_files': c.files + extra, 'wall_time_s': c.wall_time_s,
                  'timed_out_attempts': c.attempts,
                  'paper_rms': paper_rms(c.region, c.uncertainty, c.controller),
                  'metrics': c.metrics} for c in cases],
        'plots': plots,
    }
    md = ['# vswt compare', '', f'Horizon {args.horizon:g} s, control period {period:g} s, '
          f'{len(todo)} runs through the {"composed" if args.composed else "distributed"} '
          f'graph; every number from the bags.', '',
          '## Table 2: RMS of omega_r - omega_ref [rad/s], whole run', '',
          table2_markdown(cases, regions, uncertainties, variants, modes, columns), '']
    md += [f'- {n}' for n in notes] + ['', f'## Per run (t > {transient:g} s, times at the '
                                          f'actuator limits in s)', '', md_table(head, rows), '',
                                          '## Loads and actuators (whole run)', '',
                                          md_table(lhead, lrows), '']
    if conv is not None:
        md += [f'## Control period convergence (T = {period:g} s vs T/2)', '',
               md_table(*conv), '']
    return write_outputs(out, report, md, plots, wall, todo)


def _set_options(args, modes):
    """Return the options of ``--set`` (a :class:`~vswt_bringup.compare_set.SetOptions`)."""
    from ..compare_set import SetOptions
    return SetOptions(
        set=args.set, horizon=args.horizon if args.horizon_given else None,
        period=args.period, transient=getattr(args, 'transient', None),
        step_timeout=getattr(args, 'step_timeout', None),
        retries=getattr(args, 'retries', None),
        wind_measurements=None if modes is None else tuple(modes),
        seeds=None if getattr(args, 'seeds', None) is None else tuple(args.seeds),
        controllers=args.controllers,
        user_controllers=parse_user_controllers(getattr(args, 'controller_cmd', ())),
        params=tuple(args.params), composed=bool(args.composed),
        engine=args.engine, jobs=args.jobs, scheduler=getattr(args, 'scheduler', None),
        connect_timeout_s=getattr(args, 'connect_timeout', 10.0),
        resume=bool(getattr(args, 'resume', False)), bags=getattr(args, 'bags', 'all'),
        out=args.out, plots=not args.no_plots)

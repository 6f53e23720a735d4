"""``vswt run``: run a scenario through the node graph and record it (:mod:`..launch`)."""

from __future__ import annotations

import json
import os

from . import add_live_arguments


def register(sub) -> None:
    """Add the ``vswt run`` subcommand to ``sub``."""
    p = sub.add_parser('run', help='run a scenario through the node graph and record it',
                       description='Start the node graph of a scenario, step it in lockstep, '
                                   'record every topic to a bag and print a summary.')
    p.add_argument('--scenario', default=None,
                   help='scenario parameter file (default: config/scenarios/region2.yaml)')
    p.add_argument('--controller', default=None,
                   help='controller node to run (overrides the scenario), e.g. swtc; '
                        '"external": start everything else and wait for a node publishing '
                        '/command that you start yourself (docs/writing-a-controller.md)')
    p.add_argument('--controller-cmd', default=None, metavar='"CMD ..."',
                   help='start CMD as the controller process (your own node, any language); '
                        'it gets the run\'s environment and --ros-args --params-file <the '
                        'run\'s parameter files> appended')
    p.add_argument('--controller-name', default=None, metavar='NAME',
                   help='name of that controller in the summary (default: external); name '
                        'it after its ROS node to give it a section of its own in the '
                        'parameter files (NAME: ros__parameters: ...), passed to it with the '
                        "run's files and checked against what it declares before step 0")
    p.add_argument('--out', default=None,
                   help='run directory to create (default: runs/<scenario>-<time>)')
    p.add_argument('--composed', action='store_true',
                   help='all nodes in one process on one executor instead of one process each')
    p.add_argument('--engine', choices=('graph', 'core'), default='graph',
                   help='graph (default): the ROS 2 node graph; core: the same nodes\' steps in '
                        'one process without ROS, the same numbers bit for bit, for '
                        'campaigns and studies (docs/engine.md)')
    p.add_argument('--bag', nargs='?', const='always', default='never',
                   choices=('never', 'always', 'failed'),
                   help='with --engine core: also write the bag a graph run writes (always, '
                        'the default of a bare --bag; failed: only of a run that did not '
                        'complete)')
    p.add_argument('--turbine', default=None,
                   help='turbine parameter file (default: config/turbine.yaml)')
    p.add_argument('--wind-measurement', default=None,
                   choices=('true', 'anemometer', 'estimator'),
                   help="the control side's /wind (overrides the scenario): the true wind, a "
                        'nacelle anemometer or a wind estimator (docs/wind_measurement.md)')
    p.add_argument('--horizon', type=float, default=None,
                   help='simulated seconds (overrides the scenario)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS_DOMAIN_ID of the run (default: a free one, reserved for the run)')
    p.add_argument('--only', default=None,
                   help='comma-separated nodes to start here (the rest run elsewhere), '
                        'e.g. plant,wind')
    p.add_argument('--params', action='append', default=[], metavar='FILE',
                   help='extra ROS 2 parameter file for every node, after the scenario '
                        '(later files win; repeatable)')
    p.add_argument('--variant', choices=('literal', 'corrected'), default=None,
                   help="parameter files of this variant of the paper's laws for the run's "
                        'controller (config/variants/VARIANT; a full-range law\'s composed '
                        'from its sub-laws\'), before the --params files')
    p.add_argument('--realtime', type=str, nargs='?', const='1.0', default=None,
                   metavar='FACTOR',
                   help='pace the run against the wall clock: step k starts no earlier than '
                        't0 + k T / FACTOR (default 1.0: real time); reports lateness and '
                        'overruns; the results are those of an unpaced run')
    p.add_argument('--rt-priority', type=str, default=None, metavar='N',
                   help='with --realtime: run every node of the graph under SCHED_FIFO '
                        'priority N (1-98), so that other processes cannot delay a step; '
                        'needs CAP_SYS_NICE, root or an rtprio limit')
    add_live_arguments(p, 'every recorded topic', '; the bag keeps every message')
    p.add_argument('--series', default=None, metavar='FILE.npz',
                   help='also write the channels decoded from the bag for the summary (wind, '
                        'rotor speed, command, plant state) to FILE as numpy .npz '
                        '(vswt_analysis.series.read_series reads it)')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.set_defaults(func=_cmd_run)


def _variant_files(args) -> list[str]:
    """Return the parameter files of ``--variant`` for the run's controller (none without it)."""
    if not args.variant:
        return []
    from vswt_common.config import find_config, load_params_file
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS

    from ..compare import variant_files
    sections = load_params_file(args.scenario or find_config('scenarios/region2.yaml')).sections
    controller = args.controller or sections.get('vswt', {}).get('controller', 'swtc')
    region = int(sections.get('/**', {}).get('region', 2))
    nodes = [controller, *REQUIRED_OBSERVERS.get(controller, ())]
    return variant_files(args.variant, nodes, region)


def _cmd_run(args) -> int:
    from ..launch import RunOptions, run_scenario
    options = RunOptions(scenario=args.scenario, controller=args.controller,
                         controller_cmd=args.controller_cmd,
                         controller_label=args.controller_name, out=args.out,
                         composed=args.composed, turbine=args.turbine, horizon=args.horizon,
                         domain_id=args.domain_id,
                         only=[n for n in (args.only or '').split(',') if n] or None,
                         progress=not args.no_progress,
                         realtime=args.realtime, rt_priority=args.rt_priority,
                         live_port=args.live_port if args.live else None,
                         live_rate=args.live_rate,
                         extra_files=_variant_files(args)
                         + [os.path.abspath(f) for f in args.params],
                         wind_measurement=args.wind_measurement,
                         series_out=os.path.abspath(args.series) if args.series else None,
                         engine=args.engine, bag=args.bag)
    result = run_scenario(options)
    if args.json:
        print(json.dumps(result.summary, indent=2))
    else:
        print(result.summary_text())
    return result.exit_code

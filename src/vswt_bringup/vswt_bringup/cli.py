"""``vswt``: the testbed's command line (launcher and analysis).

``vswt run`` starts the node graph of a scenario, each node in its own process (or all in
one process with ``--composed``), steps it in lockstep to the horizon, records every
topic into a rosbag2 MCAP bag and prints a summary computed from that bag.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from vswt_common.config import ConfigError


def _add_run_parser(sub):
    p = sub.add_parser('run', help='run a scenario through the node graph and record it',
                       description='Start the node graph of a scenario, step it in lockstep, '
                                   'record every topic to a bag and print a summary.')
    p.add_argument('--scenario', default=None,
                   help='scenario parameter file (default: config/scenarios/region2.yaml)')
    p.add_argument('--controller', default=None,
                   help='controller node to run (overrides the scenario), e.g. swtc')
    p.add_argument('--out', default=None,
                   help='run directory to create (default: runs/<scenario>-<time>)')
    p.add_argument('--composed', action='store_true',
                   help='all nodes in one process on one executor instead of one process each')
    p.add_argument('--turbine', default=None,
                   help='turbine parameter file (default: config/turbine.yaml)')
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
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.set_defaults(func=_cmd_run)


def _cmd_run(args) -> int:
    from .launch import RunOptions, run_scenario
    options = RunOptions(scenario=args.scenario, controller=args.controller, out=args.out,
                         composed=args.composed, turbine=args.turbine, horizon=args.horizon,
                         domain_id=args.domain_id,
                         only=[n for n in (args.only or '').split(',') if n] or None,
                         progress=not args.no_progress,
                         extra_files=[os.path.abspath(f) for f in args.params])
    result = run_scenario(options)
    if args.json:
        print(json.dumps(result.summary, indent=2))
    else:
        print(result.summary_text())
    return result.exit_code


#: Modules that add a subcommand: each has ``register(subparsers)`` which adds its parser
#: and sets ``func`` (taking the parsed args, returning the exit code).
SUBCOMMAND_MODULES = ('table1', 'compare', 'campaign', 'info', 'report', 'replay',
                      'rosco_tune_cmd')


def build_parser() -> argparse.ArgumentParser:
    """Return the ``vswt`` argument parser with every subcommand."""
    import importlib
    parser = argparse.ArgumentParser(prog='vswt', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    _add_run_parser(sub)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(f'{__package__}.{name}')
        except ModuleNotFoundError as exc:
            if exc.name != f'{__package__}.{name}':
                raise
            continue
        module.register(sub)
    return parser


def main(argv=None) -> int:
    """Run one subcommand; exit codes: its own, 2 for bad input, 128 + N on signal N.

    SIGINT, SIGTERM and SIGHUP all stop a command like Ctrl-C (:mod:`.children`): every
    process it started is stopped, recordings are closed, and the exit code is
    ``128 + signal number`` with one line naming the signal.
    """
    from . import children
    children.install()
    parser = build_parser()
    args = parser.parse_args(argv)
    say_stop = False
    try:
        code = args.func(args)
        if children.stop_requested() and code == 0:   # after the work was done
            code, say_stop = children.stop_exit_code(), True
    except ConfigError as exc:
        print(f'vswt {args.command}: {exc}', file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code, say_stop = children.stop_exit_code(), True
    if say_stop:
        print(f'vswt {args.command}: stopped by '
              f'{children.signal_name(children.stop_signal() or 2)}; exit code {code}',
              file=sys.stderr, flush=True)
    raise SystemExit(code)


if __name__ == '__main__':  # pragma: no cover
    main()

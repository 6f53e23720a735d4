"""``vswt campaign``: options, checks and the campaign's course (docs/campaigns.md).

The campaign file, its expansion and the Dask engine are :mod:`vswt_bringup.campaign`;
the tables, summary and plots :mod:`vswt_analysis.campaign_report`.
"""

from __future__ import annotations

import argparse
import os
import time

from vswt_analysis.campaign_report import load_stored, write_report
from vswt_common.config import ConfigError, find_config

from .. import children
from ..campaign import (
    BAG_POLICIES,
    EngineOptions,
    check_seeds,
    execute_campaign,
    expand,
    load_campaign,
    select,
    wind_measurement_arg,
)

__all__ = ['check_seeds', 'register', 'select', 'wind_measurement_arg']


def register(subparsers) -> None:
    """Add the ``campaign`` subcommand."""
    p = subparsers.add_parser(
        'campaign', help='controller x wind speed x seed sweep on Dask, resumable, with '
                         'AEP and lifetime DELs (docs/campaigns.md)',
        description='Run every case of a campaign file (config/campaigns/*.yaml) on a '
                    'local or remote Dask cluster, each as its own composed run, and '
                    'write per-case, per-bin and per-controller tables, a Markdown summary '
                    'and plots.')
    p.add_argument('file', nargs='?', default=None,
                   help='campaign file, or a name in config/campaigns (e.g. smoke); '
                        '`vswt campaign report DIR` prints the tables of a campaign '
                        'directory again from its stored cases (runs nothing)')
    p.add_argument('report_dir', nargs='?', default=None, metavar='DIR',
                   help=argparse.SUPPRESS)
    p.add_argument('--out', default=None,
                   help='campaign directory (default: runs/campaign-<name>-<time>); on a '
                        'cluster a file system every worker shares')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None,
                       help='local worker processes, one case each at a time (default: the '
                            'number of cores)')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='an existing Dask scheduler, e.g. tcp://head:8786')
    p.add_argument('--connect-timeout', type=float, default=10.0,
                   help='seconds to reach --scheduler before giving up (default 10)')
    p.add_argument('--resume', action='store_true',
                   help='run only the cases of --out without a result or whose result '
                        'failed')
    p.add_argument('--bags', choices=BAG_POLICIES, default='all',
                   help='bags kept under --out: all (default), failed (only of cases not '
                        'completed), none')
    p.add_argument('--stop-grace', type=float, default=60.0,
                   help='seconds the runs in flight get to stop after Ctrl-C (default 60)')
    p.add_argument('--report', default=None, metavar='DIR',
                   help='recompute the tables, summary and plots of a campaign directory '
                        'from its stored cases (runs nothing)')
    p.add_argument('--wind-measurement', nargs='+', default=None, metavar='MODE',
                   help="control-side winds to run every case under (true, anemometer, "
                        "estimator; overrides the file's wind_measurements; default: the "
                        "file's, else the scenario's)")
    p.add_argument('--seeds', nargs='+', type=int, default=None, metavar='SEED',
                   help="turbulence seeds of every speed (overrides the file's seeds or "
                        "seeds_per_speed), e.g. --seeds 1 for a first look at a larger "
                        'campaign; its results count for the full one in the same --out '
                        '(--resume)')
    p.add_argument('--engine', choices=('graph', 'core'), default=None,
                   help="where the built-in laws' cases run: core (the ROS-free core engine, "
                        "the same numbers bit for bit; the default unless the file says "
                        "engine: graph) or graph (each case through the node graph, with its "
                        "bag); a user's controller always runs on the graph")
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    p.set_defaults(func=_cmd_campaign)


def _check_args(args) -> None:
    if args.file == 'report' and args.report is None:
        if args.report_dir is None:
            raise ConfigError('vswt campaign report DIR: give the campaign directory, e.g. '
                              'vswt campaign report runs/campaign-dlc11')
        args.file, args.report, args.print_report = None, args.report_dir, True
    elif args.report_dir is not None:
        raise ConfigError(f'unexpected argument {args.report_dir!r}: give one campaign FILE '
                          f'(or `vswt campaign report DIR`)')
    if args.report is not None:
        if args.file or args.resume or args.scheduler or args.workers is not None \
                or args.seeds is not None:
            raise ConfigError('--report DIR recomputes a finished campaign: give it alone '
                              '(no FILE, --resume, --workers, --scheduler or --seeds)')
        return
    if args.file is None:
        raise ConfigError('give a campaign FILE (e.g. config/campaigns/smoke.yaml) or '
                          '--report DIR')
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers} must be >= 1')
    if not args.connect_timeout > 0:
        raise ConfigError(f'--connect-timeout {args.connect_timeout:g} must be > 0 [s]')
    if not args.stop_grace > 0:
        raise ConfigError(f'--stop-grace {args.stop_grace:g} must be > 0 [s]')
    if args.resume and args.out is None:
        raise ConfigError('--resume needs --out DIR, the campaign directory to complete')
    check_seeds(args.seeds)


def _cmd_campaign(args) -> int:
    from vswt_common.turbine import load_turbine_parameters
    _check_args(args)
    if args.report is not None:
        manifest, results = load_stored(args.report)
        write_report(args.report, manifest, results, plots=not args.no_plots)
        summary_md = os.path.join(args.report, 'summary.md')
        if getattr(args, 'print_report', False):
            with open(summary_md, encoding='utf-8') as f:
                print(f.read(), end='')
        print(f'vswt campaign: report of {args.report} rewritten from {len(results)} stored '
              f'case results ({summary_md})')
        return 0
    campaign = select(load_campaign(args.file), args.seeds,
                      wind_measurement_arg(getattr(args, 'wind_measurement', None)))
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    cases = expand(campaign, turbine, engine=args.engine)
    out = args.out or os.path.join(
        'runs', f'campaign-{campaign.name}-{time.strftime("%Y%m%d-%H%M%S")}')
    engine = EngineOptions(
        workers=args.workers or os.cpu_count() or 1, scheduler=args.scheduler,
        connect_timeout_s=args.connect_timeout, resume=args.resume, bags=args.bags,
        retries=campaign.data['retries'], stop_grace_s=args.stop_grace)
    done = execute_campaign(
        campaign.name, cases, out, engine,
        manifest_extra={'name': campaign.name, 'file': campaign.path,
                        'campaign': campaign.data, 'scenario': campaign.scenario})
    if done.stopped:
        return children.stop_exit_code()
    write_report(out, done.manifest, done.result_dicts(), plots=not args.no_plots,
                 wall_time_s=done.wall_s)
    print(f'wrote {os.path.join(out, "summary.md")}, {os.path.join(out, "results")}/*.csv',
          flush=True)
    return 1 if any(r.status != 'completed' for r in done.results.values()) else 0

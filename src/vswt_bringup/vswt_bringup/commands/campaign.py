"""``vswt campaign``: options, checks and the campaign's course (docs/campaigns.md).

The campaign file, its expansion and the Dask engine are :mod:`vswt_bringup.campaign`;
the tables, summary and plots :mod:`vswt_analysis.campaign_report`.
"""

from __future__ import annotations

import os
import sys
import time

from vswt_analysis.campaign_report import load_stored, write_json_atomic, write_report
from vswt_common.config import ConfigError, find_config

from .. import children
from ..campaign import (
    BAG_POLICIES,
    FINAL_STATUSES,
    STOP_FILE,
    Progress,
    close,
    connect,
    expand,
    load_campaign,
    run_campaign,
)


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
                   help='campaign file, or a name in config/campaigns (e.g. smoke)')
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
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    p.set_defaults(func=_cmd_campaign)


def _check_args(args) -> None:
    if args.report is not None:
        if args.file or args.resume or args.scheduler or args.workers is not None:
            raise ConfigError('--report DIR recomputes a finished campaign: give it alone '
                              '(no FILE, --resume, --workers or --scheduler)')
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


def _cmd_campaign(args) -> int:
    from vswt_common.turbine import load_turbine_parameters

    from ..launch import make_output_dir
    _check_args(args)
    if args.report is not None:
        manifest, results = load_stored(args.report)
        write_report(args.report, manifest, results, plots=not args.no_plots)
        print(f'vswt campaign: report of {args.report} rewritten from {len(results)} stored '
              f'case results ({os.path.join(args.report, "summary.md")})')
        return 0
    campaign = load_campaign(args.file)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    cases = expand(campaign, turbine)
    out = args.out or os.path.join(
        'runs', f'campaign-{campaign.name}-{time.strftime("%Y%m%d-%H%M%S")}')
    results: dict[str, dict] = {}
    if args.resume:
        if not os.path.isfile(os.path.join(out, 'manifest.json')):
            raise ConfigError(f'--resume: {out} holds no campaign (no manifest.json); run '
                              f'without --resume to start it')
        _, stored = load_stored(out)
        results = {c['id']: stored[c['id']] for c in cases if c['id'] in stored
                   and stored[c['id']]['status'] in FINAL_STATUSES}
    elif os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out, remove it, or add --resume to complete it')
    todo = [c for c in cases if c['id'] not in results]
    workers = args.workers or os.cpu_count() or 1
    client = cluster = None
    if todo:                               # before anything is created: bad address, exit 2
        client, cluster = connect(args.scheduler, workers, args.connect_timeout)
    try:
        make_output_dir(out)
        if os.path.exists(os.path.join(out, STOP_FILE)):
            os.unlink(os.path.join(out, STOP_FILE))
        manifest = {'name': campaign.name, 'file': campaign.path, 'campaign': campaign.data,
                    'scenario': campaign.scenario, 'cases': cases}
        write_json_atomic(os.path.join(out, 'manifest.json'), manifest)
        engine = ('nothing (no cluster started)' if not todo else
                  f'scheduler {args.scheduler}' if args.scheduler else
                  f'{workers} local worker process{"es" if workers > 1 else ""}')
        print(f'vswt campaign {campaign.name}: {len(cases)} cases, {len(results)} already '
              f'done, {len(todo)} to run on {engine}; output {out}', flush=True)
        t0 = time.monotonic()
        if todo:
            progress = Progress(len(todo), workers)
            with children.supervising():
                results.update(run_campaign(todo, out, client, args.bags,
                                            campaign.data['retries'], progress,
                                            grace_s=args.stop_grace))
    finally:
        if client is not None:
            close(client, cluster)
    wall = time.monotonic() - t0
    stopped = children.stop_requested()
    ran = sum(1 for c in todo if c['id'] in results)
    print(f'vswt campaign: {ran} of {len(todo)} cases run in {wall:.1f} s', flush=True)
    if stopped:
        left = len(todo) - ran
        print(f'vswt campaign: stopped by {children.signal_name(children.stop_signal() or 2)}; '
              f'{left} case(s) not done (no result written; --resume runs them)',
              file=sys.stderr, flush=True)
        return children.stop_exit_code()
    write_report(out, manifest, results, plots=not args.no_plots, wall_time_s=wall)
    print(f'wrote {os.path.join(out, "summary.md")}, {os.path.join(out, "results")}/*.csv',
          flush=True)
    return 1 if any(r['status'] != 'completed' for r in results.values()) else 0

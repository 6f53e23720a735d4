"""``vswt report BAG``: metrics, plots and metrics.json of a recorded run (no ROS needed).

The command line of :func:`vswt_analysis.report.make_report`.
"""

from __future__ import annotations

import json
import math
import sys

import vswt_bag as bagmod
from vswt_analysis.report import DEFAULT_TRANSIENT_S, ReportError, format_metrics, make_report


def register(subparsers) -> None:
    """Add the ``vswt report`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        'report', help='metrics, plots and metrics.json of a recorded bag (no ROS needed)',
        description='Compute the run metrics of a bag (RMS tracking and estimation errors, '
                    'power, time at limits, pitch travel, torque rate, fatigue loads) and '
                    'write PNG plots and metrics.json. Reads the bag without ROS.')
    p.add_argument('bag', help='bag directory, run directory of vswt run, or .mcap file')
    p.add_argument('--out', default=None,
                   help='directory for metrics.json and the plots (default: <run dir>/report, '
                        'or <bag>-report beside a bare bag)')
    p.add_argument('--region', type=int, choices=(2, 3), default=None,
                   help='operating region (default: from the run directory, else 2)')
    p.add_argument('--transient', type=float, default=DEFAULT_TRANSIENT_S,
                   help='start-up transient excluded from the "after transient" figures [s] '
                        '(default: %(default)g)')
    p.add_argument('--truth', default=None,
                   help='bag whose /truth/plant_state (and recorded estimates) the estimates '
                        'are compared with, e.g. the original bag of a re-run (default: the '
                        'source bag named by a re-run\'s summary.json)')
    p.add_argument('--turbine', default=None,
                   help='turbine parameter file (default: config/turbine.yaml)')
    p.add_argument('--no-plots', action='store_true', help='write metrics.json only')
    p.add_argument('--json', action='store_true', help='print metrics.json to stdout')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vswt report``; return the exit code."""
    try:
        doc, warnings = make_report(args.bag, args.out, args.region, args.transient,
                                    args.truth, args.turbine, plots=not args.no_plots)
    except (bagmod.BagError, ReportError) as exc:
        print(f'vswt report: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:                   # e.g. /proc/self/mem: EIO on the first read
        print(f'vswt report: cannot read {args.bag}: {exc.strerror or exc}', file=sys.stderr)
        return 2
    for w in warnings:
        print(f'vswt report: warning: {w}', file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    m = {k: (math.nan if v is None else v) for k, v in doc['metrics'].items()}
    print(f"vswt report: {doc['bag']}" + (f" (truth from {doc['truth_bag']})"
                                         if doc['truth_bag'] else ''))
    for line in format_metrics(m):
        print(line)
    print(f"  wrote {doc['out']}/metrics.json" + (
        f" and {', '.join(doc['plots'])}" if doc['plots'] else ''))
    return 0

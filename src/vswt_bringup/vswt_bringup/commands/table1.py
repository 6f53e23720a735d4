"""``vswt table1``: the paper's Table 1 (SMO/NFDO) through the node graph, from the bags."""

from __future__ import annotations

import os
import time

from vswt_analysis.table1 import CASES, analyze
from vswt_common.config import ConfigError

from ..table1 import parse_settings, run_cases


def _cmd_table1(args) -> int:
    from ..launch import find_config
    out_dir = args.out or os.path.join('runs', f'table1-{time.strftime("%Y%m%d-%H%M%S")}')
    settings = parse_settings(args.set)
    command = 'vswt table1 ' + ' '.join(
        part for part in (f'--out {out_dir}',
                          f'--horizon {args.horizon:g}' if args.horizon else '',
                          '--composed' if args.composed else '',
                          *(f'--set {s}' for s in args.set or ()),
                          '--analyze-only' if args.analyze_only else '') if part)
    from ..launch import check_not_a_file
    check_not_a_file(out_dir)
    if not args.analyze_only:
        if os.path.exists(out_dir) and os.listdir(out_dir):
            raise ConfigError(f'{out_dir} exists and is not empty; choose another --out, or '
                              f'pass --analyze-only to recompute the table from its bags')
        scenario = args.scenario or find_config('scenarios/table1.yaml')
        from ..launch import make_output_dir
        make_output_dir(out_dir)
        t0 = time.monotonic()
        results = run_cases(scenario, out_dir, args.horizon, args.composed, args.turbine,
                            settings)
        failed = {c: r for c, r in results.items() if r.exit_code != 0}
        for case, _ in CASES:
            r = results[case]
            s = r.summary
            print(f'{case}: {s["status"]}, wall {s["wall_time_s"]:.1f} s, '
                  f'{s.get("steps_per_second", 0.0):.0f} steps/s, bag {s["bag"]}')
        print(f'both runs: {time.monotonic() - t0:.1f} s wall')
        if failed:
            return max(r.exit_code for r in failed.values())
    result, text = analyze(out_dir, args.transient, command)
    print(text)
    print(f'wrote {os.path.join(out_dir, "table1.json")}, table1.md and '
          f'{len(result["plots"])} plots in {out_dir}')
    return 0


def register(subparsers) -> None:
    """Add ``vswt table1`` to the command line."""
    p = subparsers.add_parser(
        'table1', help="reproduce the paper's Table 1 (SMO/NFDO) through the node graph",
        description="Run the paper's observer test without and with uncertainty through "
                    "the node graph, then print Table 1 beside the paper's and write "
                    "table1.json, table1.md and Figs 7-12 from the recorded bags.")
    p.add_argument('--out', default=None,
                   help='directory to create (default: runs/table1-<time>)')
    p.add_argument('--horizon', type=float, default=None,
                   help='simulated seconds of each run (default: the scenario\'s, 50 s)')
    p.add_argument('--composed', action='store_true',
                   help='all nodes of a run in one process (the two runs then go in turn)')
    p.add_argument('--scenario', default=None,
                   help='scenario file (default: config/scenarios/table1.yaml)')
    p.add_argument('--turbine', default=None,
                   help='turbine parameter file (default: config/turbine.yaml)')
    p.add_argument('--transient', type=float, default=None,
                   help='start-up transient excluded from the second RMS column '
                        '(default: min(10 s, horizon / 2))')
    p.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                   help='override a scenario parameter in both runs, e.g. '
                        'smo.injection=interpolated (repeatable; /**.NAME for every node)')
    p.add_argument('--analyze-only', action='store_true',
                   help='do not run: recompute the table and plots from the bags in --out')
    p.set_defaults(func=_cmd_table1)

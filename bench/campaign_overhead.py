"""Overhead of ``vswt campaign`` on Dask against the same cases run one after another.

A small campaign (``config/campaigns/smoke.yaml`` with ``--seeds`` seeds per speed and a
``--horizon`` of its own) runs twice:

1. one after another in this process, each case through the campaign's own case runner
   (:func:`vswt_bringup.campaign.run_case`: a ``vswt run --composed`` child, its bag
   decoded, metrics computed), without Dask;
2. as ``vswt campaign --workers N`` (a LocalCluster of N single-threaded workers).

Printed figures:

* sequential: the sum of the case wall times;
* campaign: the wall time of the command (cluster start and stop, result files, tables,
  plots included), and the busiest worker's case time (the sum of the wall times of the
  cases that ran on it);
* engine overhead = campaign wall / busiest worker's case time - 1: what Dask, the result
  files and the report cost beyond running the cases (target <= 5 %);
* speed-up = sequential / campaign wall, and the mean case wall time in both modes (on
  2 cores the cases of 2 workers run slower each than alone);
* the load average before and after (the machine may be busy with other work).

    python bench/campaign_overhead.py [--horizon 60] [--seeds 2] [--workers 2] [--keep DIR]

``--campaign-dir DIR`` instead reads a campaign that has run (e.g. ``vswt campaign
turbulent --out DIR``) and prints its engine overhead and per-controller case times from
its stored results, with the wall time of its ``campaign.json`` (or ``--wall S``, the
command's own wall time, measured outside).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import proc as children_of_bench  # bench/proc.py: children die with the bench

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _load() -> str:
    with open('/proc/loadavg', encoding='utf-8') as f:
        return ' '.join(f.read().split()[:3])


def stored_figures(out: str, wall: float | None) -> int:
    """Print the engine overhead and case times of the campaign stored in ``out``."""
    from vswt_analysis.campaign_report import load_stored
    manifest, results = load_stored(out)
    if wall is None:
        with open(os.path.join(out, 'campaign.json'), encoding='utf-8') as f:
            wall = json.load(f).get('wall_time_s')
    if not wall:
        print(f'{out}: no wall time in campaign.json; give --wall S', file=sys.stderr)
        return 2
    busy: dict = {}
    per_controller: dict = {}
    for case in manifest['cases']:
        r = results.get(case['id'])
        if r is None:
            continue
        busy[(r['host'], r['pid'])] = busy.get((r['host'], r['pid']), 0.0) + r['wall_time_s']
        run = (r.get('summary') or {}).get('wall_time_s') or 0.0
        per_controller.setdefault(case['label'], []).append((r['wall_time_s'], run,
                                                             r['status']))
    total = sum(busy.values())
    busiest = max(busy.values())
    print(f'{out}: {len(results)} of {len(manifest["cases"])} cases stored, '
          f'{sum(len(v) for v in per_controller.values())} with results; '
          f'{len(busy)} worker processes')
    print(f'campaign wall {wall:.1f} s ({wall / 60:.1f} min); cases {total:.1f} s in all '
          f'({total / 60:.1f} min one after another at these case times); busiest worker '
          f'{busiest:.1f} s')
    balance = 100 * (busiest / (total / len(busy)) - 1)
    print(f'engine overhead: {100 * (wall / busiest - 1):.1f} % (campaign wall / busiest '
          f"worker's case time - 1); the busiest worker {balance:.1f} % above the mean one")
    print('controller: cases, mean case wall s (of it the run itself, the rest start-up and '
          'analysis), not completed')
    for label, rows in sorted(per_controller.items()):
        n = len(rows)
        print(f'  {label:>16}: {n}, {sum(r[0] for r in rows) / n:.1f} s '
              f'({sum(r[1] for r in rows) / n:.1f} s), '
              f'{sum(1 for r in rows if r[2] != "completed")}')
    return 0


def main() -> int:
    """Run both modes and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--horizon', type=float, default=60.0, help='simulated s per case')
    ap.add_argument('--seeds', type=int, default=2, help='seeds per speed')
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--keep', default=None, help='keep the runs in this directory')
    ap.add_argument('--campaign-dir', default=None, metavar='DIR',
                    help='print the figures of a campaign that has run (runs nothing)')
    ap.add_argument('--wall', type=float, default=None, metavar='S',
                    help="with --campaign-dir: the command's wall time [s]")
    args = ap.parse_args()
    if args.campaign_dir:
        return stored_figures(args.campaign_dir, args.wall)
    os.chdir(ROOT)
    import yaml

    from vswt_analysis.campaign_report import nan_to_none
    from vswt_bringup import campaign as cp
    from vswt_common.config import find_config
    from vswt_common.turbine import load_turbine_parameters

    work = args.keep or tempfile.mkdtemp(prefix='vswt-bench-campaign-')
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(ROOT, 'config', 'campaigns', 'smoke.yaml'), encoding='utf-8') as f:
        data = yaml.safe_load(f)
    data.update(name='bench', horizon=args.horizon, seeds_per_speed=args.seeds)
    path = os.path.join(work, 'bench.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(data, f)
    campaign = cp.load_campaign(path)
    cases = cp.expand(campaign, load_turbine_parameters(find_config('turbine.yaml')))
    print(f'campaign: {len(cases)} cases ({len(data["controllers"])} controllers x '
          f'{len(data["mean_speeds"])} speeds x {args.seeds} seeds), {args.horizon:g} s each; '
          f'{os.cpu_count()} cores; load average {_load()}', flush=True)

    seq_out = os.path.join(work, 'sequential')
    os.makedirs(seq_out, exist_ok=True)
    t0 = time.monotonic()
    seq = []
    for case in cases:
        r = cp.run_case(case, seq_out).to_dict()
        seq.append(r)
        print(f'  sequential {cp.case_label(case.to_dict())}: {r["status"]} in '
              f'{r["wall_time_s"]:.1f} s',
              flush=True)
    seq_wall = time.monotonic() - t0
    load_mid = _load()

    out = os.path.join(work, 'campaign')
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.monotonic()
    proc = children_of_bench.run([os.path.join(os.path.dirname(sys.executable), 'vswt'), 'campaign',
                           path, '--workers', str(args.workers), '--out', out],
                          capture_output=True, text=True)
    wall = time.monotonic() - t0
    if proc.returncode != 0:
        print(proc.stdout + proc.stderr)
        return 1
    busy: dict = {}
    walls = []
    for case in cases:
        with open(os.path.join(out, case.dir, 'result.json'), encoding='utf-8') as f:
            r = json.load(f)
        busy[r['pid']] = busy.get(r['pid'], 0.0) + r['wall_time_s']
        walls.append(r['wall_time_s'])
    same = all(
        json.loads(Path(out, c.dir, 'result.json').read_text(encoding='utf-8'))['metrics']
        == json.loads(json.dumps(nan_to_none(s['metrics'])))
        for c, s in zip(cases, seq, strict=False))
    busiest = max(busy.values())
    seq_sum = sum(r['wall_time_s'] for r in seq)
    print(f'sequential: {seq_wall:.1f} s wall, {seq_sum:.1f} s of cases, mean case '
          f'{seq_sum / len(cases):.1f} s')
    print(f'campaign --workers {args.workers}: {wall:.1f} s wall; busiest worker '
          f'{busiest:.1f} s of cases ({len(busy)} workers used), mean case '
          f'{sum(walls) / len(walls):.1f} s')
    print(f'engine overhead: {100 * (wall / busiest - 1):.1f} % (campaign wall / busiest '
          f'worker\'s case time - 1)')
    print(f'speed-up against one after another: {seq_wall / wall:.2f}x')
    print(f'metrics identical to the sequential runs: {"yes" if same else "NO"}')
    print(f'load average: {load_mid} after the sequential runs, {_load()} at the end')
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())

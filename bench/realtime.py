#!/usr/bin/env python3
"""Real-time pacing figures of ``vswt run --realtime``: achieved factor, lateness, overruns.

    .venv/bin/python bench/realtime.py [--horizon 600] [--periods 0.01 0.001] [--factor 1]
                                       [--rt-priorities 0 50]

Runs the Region II SWTC scenario through the distributed graph once per control period and
real-time priority (0: ordinary scheduling; N: ``--rt-priority N``, every node under
SCHED_FIFO), paced at FACTOR, and prints the timing summary the run reports (summary.json
``realtime``), with the machine's load average before and after. Wrap it in
``tools/with_cpu_hogs.sh -n 2`` to see the figures on a loaded machine. Targets at 100 Hz
for 600 s on the 2-core machine: achieved factor 1.000 +- 0.001, p99 lateness <= 2 ms,
overruns < 0.1 %.
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import proc as children_of_bench  # bench/proc.py: children die with the bench

ROOT = Path(__file__).resolve().parents[1]
VSWT = Path(sys.executable).parent / 'vswt'


def run(horizon: float, period: float, factor: float, out: Path, priority: int = 0) -> dict:
    """One paced run; return its summary."""
    params = out.with_suffix('.yaml')
    params.write_text(f'/**:\n  ros__parameters:\n    control_period: {period!r}\n')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    cmd = [str(VSWT), 'run', '--horizon', repr(horizon), '--realtime', repr(factor),
           '--params', str(params), '--out', str(out), '--no-progress', '--json']
    if priority:
        cmd += ['--rt-priority', str(priority)]
    r = children_of_bench.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f'run failed ({r.returncode}): {r.stderr.strip().splitlines()[-1:]}')
    return json.loads(r.stdout)


def main(argv=None) -> int:
    """Run the benchmark; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--horizon', type=float, default=600.0)
    p.add_argument('--periods', type=float, nargs='+', default=[0.01, 0.001])
    p.add_argument('--factor', type=float, default=1.0)
    p.add_argument('--rt-priorities', type=int, nargs='+', default=[0, 50],
                   help='0: ordinary scheduling; N: --rt-priority N')
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix='vswt-bench-rt-') as tmp:
        for period in args.periods:
            for prio in args.rt_priorities:
                load0 = os.getloadavg()[0]
                s = run(args.horizon, period, args.factor, Path(tmp) / f'T{period:g}-p{prio}',
                        prio)
                rt = s['realtime']
                rows.append((period, prio, rt, load0, os.getloadavg()[0]))
                print(f'done: {period:g} s, priority {prio}', file=sys.stderr, flush=True)
    print(f'--realtime {args.factor:g}, Region II SWTC, distributed, {args.horizon:g} s '
          f'simulated, {os.cpu_count()} cores')
    print(f'{"period":>8} {"sched":>8} {"steps":>7} {"factor":>8} {"p50 ms":>8} {"p95 ms":>8} '
          f'{"p99 ms":>8} {"max ms":>8} {"overruns":>9} {"share %":>8} {"load":>10}')
    for period, prio, rt, l0, l1 in rows:
        sched = f'FIFO {prio}' if prio else 'other'
        print(f'{period * 1e3:6g}ms {sched:>8} {rt["steps"]:7d} {rt["achieved_factor"]:8.4f} '
              f'{rt["lateness_p50_ms"]:8.3f} {rt["lateness_p95_ms"]:8.3f} '
              f'{rt["lateness_p99_ms"]:8.3f} {rt["lateness_max_ms"]:8.3f} {rt["overruns"]:9d} '
              f'{100 * rt["overrun_share"]:8.3f} {l0:4.1f}->{l1:4.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

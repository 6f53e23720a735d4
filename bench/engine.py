"""The core engine's speed: steps/s of every built-in law, in one process, without ROS.

Each law runs its paper scenario (Region II: SWTC, QFT, SMC, QSMC, ROSCO; Region III: PI)
with the corrected variant, through :func:`vswt_bringup.engine.run_core` (what
``vswt run --engine core`` runs), and the wall time of one 600 s QSMC case is measured
the same way. The numbers are those of the graph, bit for bit (docs/engine.md). Its bag
(``--bag``) is then written twice, side by side: each topic's messages serialized at once
(:class:`vswt_bag.fixed_cdr.FixedLayout`, what the engine does) and one message at a time
through mcap-ros2-support's encoder (what it did before); both bags hold the same payloads.

    python bench/engine.py [--horizon 60] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import sys
import tempfile
import time

LAWS = (('swtc', 2), ('pi', 3), ('qft', 2), ('smc', 2), ('qsmc', 2), ('rosco', 2),
        ('qsmc', 3))


def _bag_writes(recording, period_ns: int) -> dict:
    """Write the recording's bag in bulk and one message at a time; return both wall times."""
    from types import SimpleNamespace
    from unittest import mock

    from vswt_bag import iter_messages
    from vswt_bringup import engine_bag
    setups = {'clock': SimpleNamespace(values={'control_period': period_ns * 1e-9})}
    out: dict = {}
    payloads = {}
    with tempfile.TemporaryDirectory(prefix='vswt-bench-bag-') as tmp:
        for how in ('bulk', 'one_by_one'):
            bag = os.path.join(tmp, how)
            patch = (mock.patch.object(engine_bag, 'payloads', engine_bag.payloads_one_by_one)
                     if how == 'one_by_one' else contextlib.nullcontext())
            with patch:
                t0 = time.perf_counter()
                out['messages'] = engine_bag.write_bag(bag, recording, setups, 'qsmc')
                out[f'{how}_s'] = time.perf_counter() - t0
            payloads[how] = [(topic, t, bytes(d)) for topic, _type, t, d in iter_messages(bag)]
    out['same_payloads'] = payloads['bulk'] == payloads['one_by_one']
    return out


def _core_run(controller: str, region: int, horizon: float, bag: bool = False) -> dict:
    from vswt_bringup.engine_check import Case, record_core, scenario_files
    case = Case(controller, region, False, 'true')
    with tempfile.TemporaryDirectory(prefix='vswt-bench-engine-') as tmp:
        scenario, extra = scenario_files(case, horizon, tmp)
        stats: dict = {}
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):        # ROSCO's banner
            code, message, recording, period_ns = record_core(scenario, controller, extra,
                                                              'true', stats)
        wall = time.perf_counter() - t0
    steps = recording.count('/command')
    bag_writes = _bag_writes(recording, period_ns) if bag else None
    return {'rc': code, 'message': message, 'wall_s': wall, 'steps': steps, 'bag': bag_writes,
            'stepping_s': stats['wall_time'],       # the loop alone, setup left out
            'steps_per_second': steps / stats['wall_time'] if stats['wall_time'] > 0 else 0.0}


def measure(horizon: float = 60.0, repeats: int = 3) -> dict:
    """{law label: {'steps_per_second': [...]}, 'qsmc_600s': {...}}."""
    out: dict = {}
    for controller, region in LAWS:
        label = f'{controller} (Region {"II" if region == 2 else "III"})'
        runs = [_core_run(controller, region, horizon) for _ in range(repeats)]
        out[label] = {'steps_per_second': [r['steps_per_second'] for r in runs],
                      'rc': [r['rc'] for r in runs]}
    out['qsmc_600s'] = _core_run('qsmc', 2, 600.0, bag=True)
    return out


def lines(figures: dict) -> list[str]:
    """Return the rows ``bench/run.py`` prints for the core engine."""
    rows = []
    for label, f in figures.items():
        if label == 'qsmc_600s':
            continue
        sps = f['steps_per_second']
        rows.append(f'(6) core engine, {label:24s} {min(sps):9.0f} {statistics.median(sps):9.0f} '
                    f'{max(sps):9.0f} steps/s')
    q = figures['qsmc_600s']
    rows.append(f'(6) core engine, one 600 s QSMC case (Region II): {q["wall_s"]:.1f} s wall '
                f'({q["stepping_s"]:.1f} s stepping), {q["steps_per_second"]:.0f} steps/s')
    b = q.get('bag')
    if b:
        rows.append(f'(6) its bag ({b["messages"]} messages): {b["bulk_s"]:.2f} s serialized per '
                    f'topic, {b["one_by_one_s"]:.2f} s one message at a time; same payloads: '
                    f'{"yes" if b["same_payloads"] else "NO"}')
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--horizon', type=float, default=60.0)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    figures = measure(a.horizon, a.repeats)
    if a.json:
        print(json.dumps(figures, indent=1))
    else:
        print(f'load average {os.getloadavg()[0]:.2f}; {"min":>9s} {"median":>9s} {"max":>9s}',
              file=sys.stderr)
        print('\n'.join(lines(figures)))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

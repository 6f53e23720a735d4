"""The core engine's speed: steps/s of every built-in law, in one process, without ROS.

Each law runs its paper scenario (Region II: SWTC, QFT, SMC, QSMC, ROSCO; Region III: PI;
the full-range laws the through-rated step of ``engine_check``, two switches of region)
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
        ('qsmc', 3), ('swtc_pi', 0), ('qft_full', 0), ('smc_full', 0), ('qsmc_full', 0))
REGION_NAMES = {0: 'full range', 2: 'Region II', 3: 'Region III'}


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
            'loop': stats.get('loop', ''),
            'steps_per_second': steps / stats['wall_time'] if stats['wall_time'] > 0 else 0.0}


@contextlib.contextmanager
def _python_loop(on: bool):
    """Run the engine's steps after step 0 in Python (``VSWT_ENGINE_KERNEL=0``) if ``on``."""
    old = os.environ.get('VSWT_ENGINE_KERNEL')
    if on:
        os.environ['VSWT_ENGINE_KERNEL'] = '0'
    try:
        yield
    finally:
        if on:
            if old is None:
                os.environ.pop('VSWT_ENGINE_KERNEL', None)
            else:
                os.environ['VSWT_ENGINE_KERNEL'] = old


def measure(horizon: float = 60.0, repeats: int = 3) -> dict:
    """Measure each law with the compiled loop and with the Python loop, interleaved.

    Returns {law label: {'steps_per_second': [...], 'python_steps_per_second': [...],
    'loop': ...}, 'qsmc_600s': {...}, 'qsmc_600s_python_loop': {...}}.
    """
    out: dict = {}
    for controller, region in LAWS:
        label = f'{controller} ({REGION_NAMES[region]})'
        runs, python = [], []
        _core_run(controller, region, 1.0)      # load the kernels of this law (not timed)
        for _ in range(repeats):
            runs.append(_core_run(controller, region, horizon))
            with _python_loop(True):
                python.append(_core_run(controller, region, horizon))
        out[label] = {'steps_per_second': [r['steps_per_second'] for r in runs],
                      'python_steps_per_second': [r['steps_per_second'] for r in python],
                      'loop': runs[0]['loop'], 'rc': [r['rc'] for r in runs + python]}
    out['qsmc_600s'] = _core_run('qsmc', 2, 600.0, bag=True)
    with _python_loop(True):
        out['qsmc_600s_python_loop'] = _core_run('qsmc', 2, 600.0)
    return out


def lines(figures: dict) -> list[str]:
    """Return the rows ``bench/run.py`` prints for the core engine."""
    rows = []
    for label, f in figures.items():
        if label.startswith('qsmc_600s'):
            continue
        for key, how in (('steps_per_second', f['loop'].split(' ')[0]),
                         ('python_steps_per_second', 'python')):
            sps = f.get(key)
            if sps:
                rows.append(f'(6) core engine, {label:22s} {how:8s} {min(sps):9.0f} '
                            f'{statistics.median(sps):9.0f} {max(sps):9.0f} steps/s')
    for key, how in (('qsmc_600s', 'compiled loop'), ('qsmc_600s_python_loop', 'Python loop')):
        q = figures.get(key)
        if q:
            rows.append(f'(6) core engine, one 600 s QSMC case (Region II), {how}: '
                        f'{q["wall_s"]:.1f} s wall ({q["stepping_s"]:.2f} s stepping), '
                        f'{q["steps_per_second"]:.0f} steps/s')
    q = figures['qsmc_600s']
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
        print(f'load average {os.getloadavg()[0]:.2f}; {"loop":>8s} {"min":>9s} '
              f'{"median":>9s} {"max":>9s}', file=sys.stderr)
        print('\n'.join(lines(figures)))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

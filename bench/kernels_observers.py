"""Per-step cost of the observers' kernels against the pure-Python code they replaced.

SMO (eqs 25-39), NFDO (eqs 41-52), the wind-speed EKF and the nacelle anemometer, each
stepped along the same recorded closed-loop trajectory (plant + SMO + NFDO + QSMC,
Region II or III of config/scenarios, ``--steps`` control periods), once with the former
pure-Python implementations (the reference copies in tests/unit/test_kernels_observers.py)
and once with the kernels; µs per call from Python, best of ``--repeats``. Then the time to
import the modules and make the first call of each, in a fresh interpreter, with an empty
compile cache (cold: compiles) and again with that cache (warm: loads).

    python bench/kernels_observers.py [--steps 6000] [--repeats 5] [--region 2]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import proc as children_of_bench  # bench/proc.py: children die with the bench

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'tests', 'unit'))

FIRST_CALL = r'''
import time
t0 = time.perf_counter()
from vswt_common.turbine import load_turbine_parameters
from vswt_plant.model import TurbineModel
from vswt_observers.smo import SlidingModeObserver
from vswt_observers.nfdo import FrictionDisturbanceObserver
from vswt_observers.wind_estimator import WindSpeedEstimator, load_wind_estimator_parameters
from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
p = load_turbine_parameters(); m = TurbineModel(p)
t1 = time.perf_counter()
s = SlidingModeObserver(m, [1.2, 0.05, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
xh = s.start(1.26); xh = s.advance([0.5, 3e4], 7.0, 1.26, 0.01)
t2 = time.perf_counter()
d = FrictionDisturbanceObserver(m); d.start(xh); d.advance(xh, [0.5, 3e4], 7.0, 0.01)
t3 = time.perf_counter()
e = WindSpeedEstimator(load_wind_estimator_parameters(), p, 0.01); e.step(1.26)
e.step(1.26, 0.5, 3e4)
t4 = time.perf_counter()
a = NacelleAnemometer(load_anemometer_parameters(), p, 0.01); a.step(7.0, 1.26, 0.0)
t5 = time.perf_counter()
print({'import': t1 - t0, 'smo': t2 - t1, 'nfdo': t3 - t2, 'estimator': t4 - t3,
       'anemometer': t5 - t4, 'total': t5 - t0})
'''


def per_call(fn, n, repeats):
    """Best-of-``repeats`` µs per call over a run of n - 1 calls: (wall, CPU of this process).

    On a shared machine the CPU time (``time.process_time``) excludes the time the process
    waits for a core, so it is the cost of the call; the wall time includes the waiting.
    """
    wall = cpu = float('inf')
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return 1e6 * wall / (n - 1), 1e6 * cpu / (n - 1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=6000)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--region', type=int, default=2, choices=(2, 3))
    parser.add_argument('--json', action='store_true')
    a = parser.parse_args(argv)

    import test_kernels_observers as ref

    from vswt_common.turbine import load_turbine_parameters
    from vswt_observers.nfdo import FrictionDisturbanceObserver
    from vswt_observers.smo import SlidingModeObserver
    from vswt_observers.wind_estimator import (
        WindSpeedEstimator,
        load_wind_estimator_parameters,
    )
    from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
    from vswt_plant.model import TurbineModel

    params = load_turbine_parameters()
    model = TurbineModel(params)
    ref.STEPS = a.steps
    rec = ref.trajectory(params, model, a.region, False)
    n, T = a.steps, ref.PERIOD
    y, v, u, x = rec['y'], rec['v'], rec['u'], rec['x']
    xhat = [None] * n
    obs = ref.RefSMO(model, [1.2, 0.05, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
    xhat[0] = obs.start(y[0])
    for k in range(1, n):
        xhat[k] = obs.advance(u[k - 1], v[k - 1], y[k], T)
    v_rel = v - x[:, 4]
    est_settings, anem_settings = load_wind_estimator_parameters(), load_anemometer_parameters()

    def smo_run(cls):
        def run():
            o = cls(model, [1.2, 0.05, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
            o.start(y[0])
            for k in range(1, n):
                o.advance(u[k - 1], v[k - 1], y[k], T)
        return run

    def nfdo_run(cls):
        def run():
            o = cls(model)
            o.start(xhat[0])
            for k in range(1, n):
                o.advance(xhat[k], u[k - 1], v[k - 1], T)
        return run

    def est_run(cls):
        def run():
            e = cls(est_settings, params, T)
            e.step(y[0])
            for k in range(1, n):
                e.step(y[k], u[k - 1, 0], u[k - 1, 1])
        return run

    def anem_run(cls):
        def run():
            s = cls(anem_settings, params, T)
            for k in range(1, n):
                s.step(v_rel[k], x[k, 0], x[k, 5])
        return run

    pieces = [('SMO advance', smo_run, ref.RefSMO, SlidingModeObserver),
              ('NFDO advance', nfdo_run, ref.RefNFDO, FrictionDisturbanceObserver),
              ('wind estimator step', est_run, ref.RefEstimator, WindSpeedEstimator),
              ('anemometer step', anem_run, ref.RefAnemometer, NacelleAnemometer)]
    rows = []
    for name, make, old, new in pieces:
        make(new)()                                   # compile/load before timing
        before, before_cpu = per_call(make(old), n, a.repeats)
        after, after_cpu = per_call(make(new), n, a.repeats)
        rows.append({'piece': name, 'before_us': before, 'after_us': after,
                     'before_cpu_us': before_cpu, 'after_cpu_us': after_cpu,
                     'speedup': before_cpu / after_cpu})

    env = dict(os.environ)
    src = os.path.join(ROOT, 'src')
    env['PYTHONPATH'] = os.pathsep.join(
        [os.path.join(src, d) for d in sorted(os.listdir(src))] + [env.get('PYTHONPATH', '')])
    loads = {}
    with tempfile.TemporaryDirectory() as cache:
        env['NUMBA_CACHE_DIR'] = cache
        for label in ('cold', 'warm'):
            out = children_of_bench.run([sys.executable, '-c', FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout
            loads[label] = eval(out.strip().splitlines()[-1])   # noqa: S307 (our own dict)

    if a.json:
        print(json.dumps({'steps': n, 'region': a.region, 'per_call': rows, 'first_call': loads}))
        return
    print(f'Region {a.region}, {n} steps, best of {a.repeats}: µs per call from Python '
          f'(CPU time of the process; wall time in brackets; load {os.getloadavg()[0]:.1f})')
    print(f'{"piece":<22} {"before":>17} {"after":>15} {"speedup":>8}')
    for r in rows:
        print(f'{r["piece"]:<22} {r["before_cpu_us"]:>8.2f} [{r["before_us"]:>6.2f}] '
              f'{r["after_cpu_us"]:>6.2f} [{r["after_us"]:>6.2f}] {r["speedup"]:>7.1f}x')
    print('\nimport + first call in a fresh interpreter [s]')
    keys = ('import', 'smo', 'nfdo', 'estimator', 'anemometer', 'total')
    print(f'{"cache":<6} ' + ' '.join(f'{k:>10}' for k in keys))
    for label, d in loads.items():
        print(f'{label:<6} ' + ' '.join(f'{d[k]:>10.3f}' for k in keys))


if __name__ == '__main__':
    main()

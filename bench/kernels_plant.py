"""Per-call cost of the plant and wind-profile kernels against the code they replaced.

Side by side in one run, on a realistic trajectory (the paper's Region II case: SWTC,
wind 7 + 4 sin(0.1 t), 2,000 periods of 10 ms, with the paper's uncertainty) and a
Region III one (PI, wind 18 + 7 sin(0.1 t)):

* the plant's period step, ``PlantSimulator.advance`` (4 RK4 sub-steps), old pure-float
  loop against the compiled kernel (with and without saturation), and the kernel alone;
* the plant node's per-step extras: ``TurbineModel.outputs`` and ``uncertainty_term`` for
  one state, old numpy against new, and the bare kernels ``plant_outputs`` /
  ``uncertainty_term_into`` the node can call;
* ``profile(t)`` of the turbulence, csv (400 samples) and .hh-style interpolation
  profiles, old against new (the sinusoid, unchanged, for scale);
* the cold (empty compile cache) and warm import + first call of the modules.

The old code is the reference copy in ``tests/unit/test_kernels_plant.py``.

    PYTHONPATH=... python bench/kernels_plant.py [--repeats 5]
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import proc as children_of_bench  # bench/proc.py: children die with the bench

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / 'tests' / 'unit'))
sys.path.insert(0, str(HERE.parent / 'tests'))

T = 0.01
STEPS = 2000


def per_call(fn, n, repeats):
    """Return (min, median) µs per call of ``fn()`` that makes `n` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) / n * 1e6)
    return min(times), statistics.median(times)


def cold_and_warm():
    """Seconds to import the modules and make each kernel's first call, cache empty / warm."""
    code = '''
import time
t0 = time.perf_counter()
import numpy as np
from vswt_common.turbine import load_turbine_parameters
from vswt_plant.model import TurbineModel, Uncertainty
from vswt_plant.integrate import PlantSimulator
from vswt_wind.profiles import make_profile, CsvWind
t1 = time.perf_counter()
p = load_turbine_parameters()
m = TurbineModel(p)
unc = Uncertainty()
sim = PlantSimulator(m, [1.26, 1.26 * p.gear_ratio, 0, 0, 0, 0, 0, 0], uncertainty=unc)
x = sim.advance(np.array([0.0, 3e4]), 7.0, 0.01)
m.outputs(x, 7.0, unc)
m.uncertainty_term(x, 0.0, unc)
m.outputs(np.stack([x, x], axis=1), 7.0, unc)
w = make_profile('turbulence', {'mean_speed': 11.4, 'turbulence_class': 'A', 'seed': 1,
                                'duration': 600.0, 'time_step': 0.01, 'hub_height': 90.0})
w(1.0)
t2 = time.perf_counter()
print(f'{t1 - t0:.3f} {t2 - t1:.3f}')
'''
    cache = tempfile.mkdtemp(prefix='vswt-numba-')
    env = {**os.environ, 'NUMBA_CACHE_DIR': cache}
    rows = []
    for label in ('cold (empty cache)', 'warm (cache filled)'):
        out = children_of_bench.run([sys.executable, '-c', code], env=env, check=True,
                             capture_output=True, text=True).stdout.split()
        rows.append((label, float(out[0]), float(out[1])))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    repeats = args.repeats

    import test_kernels_plant as ref  # noqa: E402  (the reference copy of the old code)

    from vswt_common.turbine import load_turbine_parameters
    from vswt_controller.pi import PiController, PiParameters
    from vswt_controller.swtc import SwtcController
    from vswt_plant.integrate import PlantSimulator, advance_period
    from vswt_plant.model import TurbineModel, Uncertainty, plant_outputs, uncertainty_term_into
    from vswt_wind.profiles import CsvWind, SinusoidWind, make_profile

    params = load_turbine_parameters()
    model = TurbineModel(params)
    unc = Uncertainty()

    def plant_rows(region):
        """Return the plant rows of one region (its closures bind this call's values)."""
        rows = []
        if region == 'II':
            wind = SinusoidWind(mean=7.0, amplitude=4.0, frequency=0.1, phase=0.0)
            control = SwtcController(params)
            x0 = [1.26, params.gear_ratio * 1.26, 0, 0, 0, 0, 0, 0]
        else:
            wind = SinusoidWind(mean=18.0, amplitude=7.0, frequency=0.1, phase=0.0)
            pi = PiController(params, T, PiParameters(error=ref.NEG, output_units='rad'))

            def control(t, x, pi=pi):
                return pi.step(x[0])
            x0 = [1.26, 0, 0, 0, 0, 0, 0, 0]
        # the trajectory: commands, winds and states of the new plant
        sim = PlantSimulator(model, x0, uncertainty=unc)
        commands = np.empty((STEPS, 2))
        winds = np.empty(STEPS)
        states = np.empty((STEPS, 8))
        for k in range(STEPS):
            states[k] = sim.state
            winds[k] = wind(k * T)
            commands[k] = control(k * T, states[k])
            sim.advance(commands[k], winds[k], T)
        cmd_list = [np.array(c) for c in commands]
        v_list = winds.tolist()

        def old_plant():
            s = ref.RefPlantSimulator(model, x0, unc)
            for u, v in zip(cmd_list, v_list, strict=False):
                s.advance(u, v, T)

        def new_plant(saturate=True):
            s = PlantSimulator(model, x0, uncertainty=unc)
            for u, v in zip(cmd_list, v_list, strict=False):
                s.advance(u, v, T, saturate=saturate)

        def bare_kernel():
            x = np.array(x0, dtype=float)
            c = model.kernel_constants(unc)
            work, applied, out = np.empty((5, 8)), np.empty(2), np.empty(8)
            t = 0.0
            for u, v in zip(cmd_list, v_list, strict=False):
                advance_period(x, u, v, t, T, 4, True, c, work, applied, out)
                t += T

        rows.append((f'plant advance, region {region} (saturate=True)',
                     per_call(old_plant, STEPS, repeats), per_call(new_plant, STEPS, repeats)))
        rows.append((f'plant advance, region {region} (saturate=False, as the node)',
                     per_call(old_plant, STEPS, repeats),
                     per_call(lambda: new_plant(False), STEPS, repeats)))
        rows.append((f'  advance_period kernel alone, region {region}', None,
                     per_call(bare_kernel, STEPS, repeats)))

        xs = list(states)
        pairs = list(zip(xs, v_list, strict=False))
        rows.append((f'TurbineModel.outputs (1 state), region {region}',
                     per_call(lambda: [ref.ref_outputs(model, x, v, unc) for x, v in pairs],
                              STEPS, repeats),
                     per_call(lambda: [model.outputs(x, v, unc) for x, v in pairs],
                              STEPS, repeats)))
        c = model.kernel_constants(unc)
        o9, o8 = np.empty(9), np.empty(8)
        rows.append(('  plant_outputs kernel alone', None,
                     per_call(lambda: [plant_outputs(x, v, c, o9) for x, v in pairs],
                              STEPS, repeats)))
        tx = [(x, k * T) for k, x in enumerate(xs)]
        rows.append((f'TurbineModel.uncertainty_term (1 state), region {region}',
                     per_call(lambda: [ref.ref_uncertainty_term(model, x, t, unc)
                                       for x, t in tx], STEPS, repeats),
                     per_call(lambda: [model.uncertainty_term(x, t, unc) for x, t in tx],
                              STEPS, repeats)))
        rows.append(('  uncertainty_term_into kernel alone', None,
                     per_call(lambda: [uncertainty_term_into(x, t, c, o8) for x, t in tx],
                              STEPS, repeats)))
        return rows

    rows = []
    for region in ('II', 'III'):
        rows += plant_rows(region)

    # wind profiles, 60,000 calls at the 10 ms steps of a 600 s run
    times = (np.arange(60000) * T).tolist()
    turb = make_profile('turbulence', {'mean_speed': 11.4, 'turbulence_class': 'A',
                                       'seed': 1, 'duration': 600.0, 'time_step': 0.01,
                                       'hub_height': 90.0})
    rows.append(('wind turbulence profile(t)',
                 per_call(lambda: [ref.ref_turbulent(turb, t) for t in times], len(times),
                          repeats),
                 per_call(lambda: [turb(t) for t in times], len(times), repeats)))
    with tempfile.TemporaryDirectory() as tmp:
        rng = np.random.default_rng(0)
        def csv_row(n):
            sample_t = np.arange(n) * (620.0 / n)
            path = Path(tmp) / f'w{n}.csv'
            path.write_text('time,wind_speed\n' + ''.join(
                f'{float(a)!r},{float(b)!r}\n'
                for a, b in zip(sample_t, rng.uniform(3.0, 25.0, n), strict=True)))
            csv = CsvWind(str(path))
            return (f'wind csv/hh/bts interpolation profile(t), {n} samples',
                    per_call(lambda: [ref.ref_interpolate(csv.times, csv.speeds, t)
                                      for t in times], len(times), repeats),
                    per_call(lambda: [csv(t) for t in times], len(times), repeats))
        rows += [csv_row(n) for n in (400, 12000)]
    sinus = SinusoidWind(mean=7.0, amplitude=4.0, frequency=0.1, phase=0.0)
    rows.append(('wind sinusoid profile(t) (unchanged formula)', None,
                 per_call(lambda: [sinus(t) for t in times], len(times), repeats)))

    print(f'{"per call [µs], min / median over " + str(repeats) + " repeats":62s} '
          f'{"old":>15s} {"new":>15s} {"speed-up":>9s}')
    for name, old, new in rows:
        o = f'{old[0]:6.2f} / {old[1]:6.2f}' if old else ' ' * 15
        s = f'{old[0] / new[0]:8.1f}x' if old else ''
        print(f'{name:62s} {o:>15s} {new[0]:6.2f} / {new[1]:6.2f} {s:>9s}')
    print()
    print(f'{"import + first calls [s]":30s} {"import":>8s} {"first calls":>12s}')
    for label, imp, first in cold_and_warm():
        print(f'{label:30s} {imp:8.3f} {first:12.3f}')


if __name__ == '__main__':
    main()

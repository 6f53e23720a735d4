"""The ROS-free numerical core of a run, stepped in a plain loop: steps/s and cost per piece.

One step is what the graph does per control period, without messaging: the wind
profile at t_k, the controller on the measurement, the observers where the law needs
them, and the plant's RK4 over the period. With the modules of the SMO, the NFDO and the
QSMC present (``vswt_observers.smo``, ``vswt_observers.nfdo``, ``vswt_controller.qsmc``)
the QSMC loop is measured too; a piece whose module is missing, or whose interface
differs from the one used here, is reported as such and skipped.

    python bench/core.py [--steps 10000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _setups(scenario: str):
    from vswt_common.config import load_params_file
    from vswt_common.lockstep import NodeSetup
    sources = [load_params_file(os.path.join(ROOT, 'config', 'turbine.yaml')),
               load_params_file(scenario)]
    return {name: NodeSetup(name, sources) for name in ('plant', 'wind', 'swtc')}


class _Timer:
    """Accumulated perf_counter time of named pieces."""

    def __init__(self):
        self.total: dict[str, float] = {}

    def add(self, name: str, dt: float) -> None:
        self.total[name] = self.total.get(name, 0.0) + dt


def swtc_loop(steps: int, scenario: str, timer: _Timer | None = None) -> float:
    """Plant (RK4) + SWTC + wind profile for ``steps`` steps; returns the wall time [s]."""
    import numpy as np

    from vswt_controller.swtc import SwtcParameters, swtc_torque
    from vswt_plant.integrate import PlantSimulator
    from vswt_plant.model import TurbineModel
    from vswt_wind.steps import profile_from_setup
    s = _setups(scenario)
    plant, wind, swtc = s['plant'], s['wind'], s['swtc']
    turbine = plant.turbine
    model = TurbineModel(turbine)
    sim = PlantSimulator(model, np.asarray(plant.values['initial_state'], float),
                         substeps=plant.values['substeps'])
    profile = profile_from_setup(wind)
    law = SwtcParameters(efficiency=swtc.values['efficiency'],
                         drivetrain_damping=swtc.values['drivetrain_damping'],
                         torque_side=swtc.values['torque_side'])
    period = plant.values['control_period']
    perf = time.perf_counter
    y = float(sim.state[0])
    t0 = perf()
    for k in range(steps):
        t = k * period
        if timer is None:
            v = float(profile(t))
            u = np.array([0.0, swtc_torque(y, turbine, law)])
            y = float(sim.advance(u, v, period)[0])
        else:
            a = perf()
            v = float(profile(t))
            b = perf()
            u = np.array([0.0, swtc_torque(y, turbine, law)])
            c = perf()
            y = float(sim.advance(u, v, period)[0])
            d = perf()
            timer.add('wind profile', b - a)
            timer.add('SWTC (eq. 84)', c - b)
            timer.add('plant RK4', d - c)
    return perf() - t0


def qsmc_available() -> tuple[bool, str]:
    """Whether the SMO, NFDO and QSMC modules are importable (and why not)."""
    try:
        import vswt_controller.qsmc  # noqa: F401
        import vswt_observers.nfdo  # noqa: F401
        import vswt_observers.smo  # noqa: F401
    except Exception as exc:     # a module not written yet, or broken
        return False, f'{type(exc).__name__}: {exc}'
    return True, ''


def qsmc_loop(steps: int, scenario: str, timer: _Timer | None = None) -> float:
    """Plant + SMO + NFDO + QSMC in a plain loop, as the graph chains them; wall time [s].

    Per step k: the SMO takes y_k (and u_{k-1}, v_{k-1}) and gives x_hat_k; the NFDO takes
    x_hat_k and gives T_hat_Fd; the QSMC computes u_k from y_k, x_hat_k, v_k, T_hat_Fd; the
    plant integrates over [t_k, t_k + T].
    """
    import numpy as np

    from vswt_controller.qsmc import make_controller
    from vswt_observers.nfdo import FrictionDisturbanceObserver
    from vswt_observers.smo import SlidingModeObserver
    from vswt_plant.integrate import PlantSimulator
    from vswt_plant.model import TurbineModel, Uncertainty
    from vswt_wind.steps import profile_from_setup
    s = _setups(scenario)
    plant, wind = s['plant'], s['wind']
    turbine = plant.turbine
    model = TurbineModel(turbine)
    period = plant.values['control_period']
    unc = Uncertainty() if plant.values['uncertainty'] else None
    sim = PlantSimulator(model, np.asarray(plant.values['initial_state'], float),
                         uncertainty=unc, substeps=plant.values['substeps'])
    profile = profile_from_setup(wind)
    smo = SlidingModeObserver(model, [0.5, 0, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
    nfdo = FrictionDisturbanceObserver(model)
    law = make_controller(turbine, 'qsmc', plant.values['region'], None, period)
    perf = time.perf_counter
    y = float(sim.state[0])
    xhat = smo.start(y)
    nfdo.start(xhat)
    d = np.zeros(8)
    u_prev = np.zeros(2)
    v_prev = float(profile(0.0))
    t0 = perf()
    for k in range(steps):
        t = k * period
        a = perf()
        v = float(profile(t))
        b = perf()
        if k:
            xhat = smo.advance(u_prev, v_prev, y, period)
        c = perf()
        if k:
            d = nfdo.advance(xhat, u_prev, v_prev, period)
        e = perf()
        u = np.asarray(law.step(t, y, xhat, v, d), dtype=float)
        f = perf()
        y = float(sim.advance(u, v, period)[0])
        g = perf()
        u_prev, v_prev = u, v
        if timer is not None:
            timer.add('wind profile', b - a)
            timer.add('SMO (eqs 25-39)', c - b)
            timer.add('NFDO (eqs 41-52)', e - c)
            timer.add('QSMC', f - e)
            timer.add('plant RK4', g - f)
    return perf() - t0


def measure(steps: int = 10_000, repeats: int = 3, scenario: str | None = None) -> dict:
    """Figures of the core: {'swtc': {...}, 'qsmc': {...} or {'skipped': reason}}."""
    scenario = scenario or os.path.join(ROOT, 'config', 'scenarios', 'region2.yaml')
    out = {}
    loops = [('swtc', swtc_loop)]
    ok, why = qsmc_available()
    if ok:
        loops.append(('qsmc', qsmc_loop))
    else:
        out['qsmc'] = {'skipped': f'modules not importable ({why})'}
    for name, loop in loops:
        n = steps if name == 'swtc' else max(200, steps // 5)    # the QSMC loop is slower
        try:
            rates = [n / loop(n, scenario) for _ in range(repeats)]
            timer = _Timer()
            loop(n, scenario, timer)
            out[name] = {'steps_per_second': rates, 'steps': n,
                         'per_step_us': {k: 1e6 * v / n for k, v in timer.total.items()}}
        except Exception as exc:    # an interface that changed under us: say so, go on
            out[name] = {'skipped': f'{type(exc).__name__}: {exc}'}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=10_000)
    ap.add_argument('--repeats', type=int, default=3)
    a = ap.parse_args(argv)
    print(json.dumps(measure(a.steps, a.repeats), indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

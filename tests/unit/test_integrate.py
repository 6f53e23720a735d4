"""Tests of the fixed-step integration of the plant."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from vswt_controller.swtc import SwtcController
from vswt_plant.integrate import DEFAULT_SUBSTEPS, PlantSimulator, rk4_step, simulate
from vswt_plant.model import Uncertainty
from vswt_wind.profiles import SinusoidWind

PERIOD = 0.01


def region_two_start(params):
    """Consistent physical initial state for the paper's Region II run.

    The paper starts the plant at [1.26, 0, 0, ...] (rated rotor speed, generator
    at rest).  Here the generator turns with the rotor, omega_g = N_g omega_r, the
    shaft is untwisted and every other state is zero.
    """
    return np.array([1.26, params.gear_ratio * 1.26, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_rk4_exponential_decay_is_fourth_order():
    def fun(t, x):
        return -x
    errors = []
    for n in (10, 20, 40):
        x = np.array([1.0])
        for k in range(n):
            x = rk4_step(fun, k / n, x, 1.0 / n)
        errors.append(abs(x[0] - math.exp(-1.0)))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14.0 < r < 18.0 for r in ratios)


def test_rk4_time_dependent_exact_for_cubic():
    # x' = 3 t^2 -> x = t^3, integrated exactly by RK4 (Simpson's rule)
    x = rk4_step(lambda t, x: np.array([3 * t * t]), 1.0, np.array([1.0]), 0.5)
    assert x[0] == pytest.approx(1.5 ** 3, rel=1e-14)


def test_rk4_linear_system_matches_expm(model):
    A = model.state_matrix
    x0 = np.array([0.1, 5.0, 1e-3, 0.01, 0.0, 2.0, 0.0, 1e3])
    x = x0.copy()
    for k in range(100):
        x = rk4_step(lambda t, z: A @ z, k * 0.01, x, 0.01)
    expected = expm(A * 1.0) @ x0
    # error relative to each state's size over the run (T_g decays by e^-10)
    scale = np.maximum(np.abs(x0), np.abs(expected))
    assert np.max(np.abs(x - expected) / scale) < 1e-8


@pytest.mark.parametrize('unc', [None, Uncertainty()])
def test_simulator_matches_generic_rk4(model, unc):
    x0 = np.array([1.1, 105.0, 2e-3, 0.01, 0.02, 3.0, 0.1, 2e4])
    u = np.array([4.0, 2.5e4])
    v = 9.0
    substeps = 3
    sim = PlantSimulator(model, x0, uncertainty=unc, substeps=substeps, t0=2.0)
    x = x0.copy()
    t = 2.0
    h = PERIOD / substeps
    for _ in range(10):
        sim.advance(u, v, PERIOD)
        for _ in range(substeps):
            x = rk4_step(lambda s, z: model.derivatives(s, z, u, v, unc), t, x, h)
            t += h
    np.testing.assert_allclose(sim.state, x, rtol=1e-12, atol=1e-14)
    assert sim.time == pytest.approx(2.1)


def test_equilibrium_is_held(model, params):
    x, u = model.steady_state(8.0)
    sim = PlantSimulator(model, x)
    for _ in range(1000):
        sim.advance(u, 8.0, PERIOD)
    drift = np.abs(sim.state - x) / np.maximum(np.abs(x), 1e-3)
    assert drift.max() < 1e-9


def test_advance_saturates_and_reports(model, params):
    sim = PlantSimulator(model, region_two_start(params))
    sim.advance([-3.0, 1e6], 8.0, PERIOD)
    assert sim.command_saturated
    np.testing.assert_array_equal(sim.applied_command, [0.0, params.max_generator_torque])
    sim.advance([2.0, 1e4], 8.0, PERIOD)
    assert not sim.command_saturated


@pytest.mark.parametrize('u, wind, period', [
    ([float('nan'), 0.0], 8.0, PERIOD),
    ([0.0, 0.0], float('nan'), PERIOD),
    ([0.0, 0.0], 8.0, 0.0),
])
def test_advance_rejects_bad_input(model, params, u, wind, period):
    sim = PlantSimulator(model, region_two_start(params))
    with pytest.raises(ValueError):
        sim.advance(u, wind, period)


@pytest.mark.parametrize('x0, substeps', [([0.0] * 7, 1), ([float('nan')] + [0.0] * 7, 1),
                                          ([0.0] * 8, 0), ([0.0] * 8, 1.5)])
def test_simulator_rejects_bad_setup(model, x0, substeps):
    with pytest.raises(ValueError):
        PlantSimulator(model, x0, substeps=substeps)


def test_state_is_a_copy(model, params):
    sim = PlantSimulator(model, region_two_start(params))
    s = sim.state
    s[0] = 99.0
    assert sim.state[0] == 1.26


def test_simulate_shapes_and_hold(model, params):
    calls = []

    def controller(t, x):
        calls.append(t)
        return [0.0, 1e4]

    res = simulate(model, region_two_start(params), 0.5, PERIOD, controller,
                   lambda t: 7.0 + t)
    assert res.time.shape == (51,) and res.states.shape == (51, 8)
    assert res.inputs.shape == (50, 2) and res.wind_speed.shape == (50,)
    np.testing.assert_allclose(res.time, np.arange(51) * PERIOD, atol=1e-15)
    np.testing.assert_allclose(calls, res.time[:-1])
    np.testing.assert_allclose(res.wind_speed, 7.0 + res.time[:-1])
    assert not res.saturated.any()


def test_simulate_rejects_fractional_horizon(model, params):
    with pytest.raises(ValueError, match='whole number'):
        simulate(model, region_two_start(params), 0.015, PERIOD, lambda t, x: [0, 0],
                 lambda t: 7.0)


@pytest.fixture(scope='module')
def region_two_runs(model, params):
    """20 s of the paper's Region II SWTC run at 1, 2, 4, 8 and 32 RK4 sub-steps."""
    wind = SinusoidWind(mean=7.0, amplitude=4.0, frequency=0.1, phase=0.0)
    controller = SwtcController(params)
    return {n: simulate(model, region_two_start(params), 20.0, PERIOD, controller, wind,
                        substeps=n).states
            for n in (1, 2, 4, 8, 32)}


def relative_error(a, b):
    """Largest difference of each state relative to its range over the run."""
    scale = np.ptp(b, axis=0)
    scale[scale == 0] = 1.0
    return float((np.abs(a - b) / scale).max())


@pytest.mark.slow
@pytest.mark.parametrize('substeps', [1, 2, DEFAULT_SUBSTEPS])
def test_rk4_convergence_halving_step(region_two_runs, substeps):
    change = relative_error(region_two_runs[substeps], region_two_runs[2 * substeps])
    assert change < 1e-3          # the required 0.1 %
    assert change < 1e-5          # what RK4 actually achieves here


@pytest.mark.slow
def test_rk4_convergence_order(region_two_runs):
    ref = region_two_runs[32]
    errors = [relative_error(region_two_runs[n], ref) for n in (1, 2, 4)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(3.5 < q < 4.5 for q in orders)


@pytest.mark.slow
def test_region_two_run_is_physical(region_two_runs, params):
    x = region_two_runs[DEFAULT_SUBSTEPS]
    assert np.all(np.isfinite(x))
    # generator follows the rotor through the gearbox once the twist transient is over
    np.testing.assert_allclose(x[200:, 1], params.gear_ratio * x[200:, 0], rtol=1e-3)
    assert x[-1, 0] > 1.26          # the wind rises from 7 to 10.6 m/s over the 20 s


def test_paper_initial_state_runs(model, params):
    # [1.26, 0, ...]: generator at rest; the shaft spins it up within ~0.3 s
    res = simulate(model, [1.26, 0, 0, 0, 0, 0, 0, 0], 2.0, PERIOD, SwtcController(params),
                   lambda t: 7.0)
    assert np.all(np.isfinite(res.states))
    assert res.states[-1, 1] == pytest.approx(params.gear_ratio * res.states[-1, 0], rel=1e-3)

"""The friction and disturbance observer of eqs (41)-(42): Theorem 1, and what it sees on x_hat."""

import math

import numpy as np
import pytest

from vswt_observers.nfdo import FrictionDisturbanceObserver, theorem1_bound, theorem1_sup_bound
from vswt_observers.smo import SlidingModeObserver, switching_function
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import Uncertainty

PERIOD = 0.01
PLANT_X0 = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
OBSERVER_X0 = [0.06, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
WIND = 7.0
AMPLITUDE, FREQUENCY = 0.1, 0.5          # d(t) = 0.1 sin(0.5 t) on all 8 channels


def openloop(t):
    return np.array([0.5 * math.sin(0.5 * t)] * 2)


def nfdo_on_plant_state(model, uncertainty, horizon, initial_estimate=None, x0=PLANT_X0,
                        wind=WIND, **kwargs):
    """Return the NFDO fed with the plant's true state samples (the setting of Theorem 1)."""
    plant = PlantSimulator(model, x0, uncertainty=uncertainty)
    nfdo = FrictionDisturbanceObserver(model, initial_estimate=initial_estimate, **kwargs)
    n = int(round(horizon / PERIOD))
    t = PERIOD * np.arange(n + 1)
    truth = np.empty((n + 1, 8))
    est = np.empty((n + 1, 8))
    est[0] = nfdo.start(plant.state)
    truth[0] = model.uncertainty_term(plant.state, 0.0, uncertainty)
    for k in range(n):
        u = openloop(t[k])
        x = plant.advance(u, wind, PERIOD, saturate=False)
        plant.time = t[k + 1]
        est[k + 1] = nfdo.advance(x, u, wind, PERIOD)
        truth[k + 1] = model.uncertainty_term(x, t[k + 1], uncertainty)
    return t, truth, est


@pytest.mark.slow
def test_theorem1_bound_holds_along_the_true_state(model):
    """||T~(t)|| <= sqrt(2 V(t)), V from eq. (51), for ||dT_Fd/dt|| <= beta.

    Disturbance only (no friction), so T_Fd = d(t) [1, ..., 1] and
    ||dT_Fd/dt|| <= 0.1 * 0.5 * sqrt(8) = beta exactly. D_f = 2 I: kappa = 3, the
    ultimate bound is sqrt(2 M / kappa) = beta / sqrt(3) = 0.0816, while the filter's
    actual steady error is 0.1 sqrt(8) * 0.5 / |0.5j + 2| = 0.0686.
    """
    unc = Uncertainty(friction=None, disturbance_amplitude=AMPLITUDE,
                      disturbance_frequency=FREQUENCY)
    beta = AMPLITUDE * FREQUENCY * math.sqrt(8)
    for t0 in (None, [0.3, -0.2, 0.1, 0.0, 0.0, 0.5, -0.4, 0.2]):
        t, truth, est = nfdo_on_plant_state(model, unc, 20.0, initial_estimate=t0)
        err = np.linalg.norm(truth - est, axis=1)
        bound = theorem1_bound(t, 2.0, beta, err[0])
        assert np.all(err <= bound + 1e-4), (t[np.argmax(err - bound)], np.max(err - bound))
        assert np.max(err) <= theorem1_sup_bound(2.0, beta, err[0])          # eq. (52)
        late = t > 10.0
        assert np.max(err[late]) == pytest.approx(
            AMPLITUDE * math.sqrt(8) * FREQUENCY / abs(FREQUENCY * 1j + 2.0), rel=2e-2)
        assert np.max(err[late]) < beta / math.sqrt(3.0)


def test_initial_error_decays_at_rate_gamma_gain(model):
    # T_Fd = 0 and a wrong T_hat(0): eq. (46) gives T~(t) = T~(0) e^{-c t} along the true
    # state. No wind and a consistent start (omega_g = N_g omega_r) keep the drive train
    # quiet: its fast twist (14 rad/s) is what the linear interpolation of the samples
    # would blur (see the next tests).
    x0 = [0.05, 0.05 * 97.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    t, truth, est = nfdo_on_plant_state(model, None, 3.0, initial_estimate=[0.2] * 8, x0=x0,
                                        wind=0.0)
    assert np.all(truth == 0.0)
    dev = np.abs(est - 0.2 * np.exp(-2.0 * t)[:, None]).max(axis=0)
    # exact to 1e-6 but in T_g: dT_g/dt = (u2 - T_g)/tau_T bends T_g within the period
    # (rate 10 1/s), and f evaluated on the straight line between samples misses it
    assert np.all(dev[:7] < 2e-6), dev
    assert dev[7] < 2e-4, dev


def test_gamma_offset_cancels(model):
    unc = Uncertainty()
    _, _, a = nfdo_on_plant_state(model, unc, 2.0, gamma_offset=0.5)
    _, _, b = nfdo_on_plant_state(model, unc, 2.0, gamma_offset=-3.0)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_start_and_gain_matrix(model):
    nfdo = FrictionDisturbanceObserver(model, initial_estimate=[1.0] * 8)
    x0 = np.array(OBSERVER_X0)
    np.testing.assert_allclose(nfdo.start(x0), 1.0)
    np.testing.assert_allclose(nfdo.internal_state, 1.0 - (2.0 * x0 + 0.5))
    np.testing.assert_allclose(nfdo.gain_matrix, 2.0 * np.eye(8))
    with pytest.raises(RuntimeError):
        _ = FrictionDisturbanceObserver(model).estimate
    with pytest.raises(ValueError, match='0.5'):
        theorem1_bound(1.0, 0.5, 0.1, 0.0)
    with pytest.raises(ValueError):
        FrictionDisturbanceObserver(model, gamma_gain=0.0)


def test_on_the_smo_estimate_it_filters_the_output_injection(model):
    """Along x_hat the NFDO estimate is the SMO's injection, low-pass filtered at c = 2 rad/s.

    Along x_hat, eq. (25) makes x_hat_dot - f - g u the SMO's injection, so the NFDO estimate is
    that injection, low-pass filtered (docs/observers.md). With held injection inj_k over [t_k,
    t_k+1]: T_hat_k+1 = e^{-cT} T_hat_k + (1 - e^{-cT}) inj_k, up to the linear interpolation of
    x_hat inside the period.
    """
    for unc in (None, Uncertainty()):
        plant = PlantSimulator(model, PLANT_X0, uncertainty=unc)
        smo = SlidingModeObserver(model, OBSERVER_X0, 0.1, 0.1)
        nfdo = FrictionDisturbanceObserver(model)
        smo.start(plant.state[0])
        nfdo.start(smo.state)
        filtered = np.zeros(8)
        decay = math.exp(-2.0 * PERIOD)
        worst = np.zeros(8)
        for k in range(1000):
            u = openloop(k * PERIOD)
            sigma = smo.innovation
            inj = 0.1 * sigma + 0.1 * switching_function(sigma)
            x = plant.advance(u, WIND, PERIOD, saturate=False)
            plant.time = (k + 1) * PERIOD
            est = nfdo.advance(smo.advance(u, WIND, x[0], PERIOD), u, WIND, PERIOD)
            filtered = decay * filtered + (1.0 - decay) * inj
            if k > 300:          # after the drive-train transient
                worst = np.maximum(worst, np.abs(est - filtered))
        # channels 1, 3..8 follow the filtered injection closely; channel 2 carries the
        # interpolation error of the stiff drive train (A23 = 1.8e4 1/s^2 on delta)
        assert np.all(worst[[0, 2, 3, 4, 5, 6, 7]] < 2e-4), worst
        assert worst[1] < 2e-2, worst


def test_smo_and_nfdo_without_uncertainty_estimate_almost_nothing(model):
    plant = PlantSimulator(model, PLANT_X0)
    smo = SlidingModeObserver(model, OBSERVER_X0, 0.1, 0.1)
    nfdo = FrictionDisturbanceObserver(model)
    smo.start(plant.state[0])
    nfdo.start(smo.state)
    norms = []
    for k in range(1500):
        u = openloop(k * PERIOD)
        x = plant.advance(u, WIND, PERIOD, saturate=False)
        plant.time = (k + 1) * PERIOD
        norms.append(np.linalg.norm(nfdo.advance(smo.advance(u, WIND, x[0], PERIOD), u,
                                                 WIND, PERIOD)))
    norms = np.array(norms)
    # T_Fd = 0: the estimate is the filtered sign chatter of the quasi-sliding mode,
    # at most K sqrt(8) = 0.28 in norm, and far less on average once sliding
    assert norms.max() < 0.1 * math.sqrt(8)
    assert np.sqrt(np.mean(norms[1000:] ** 2)) < 0.01

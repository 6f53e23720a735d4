"""The sliding mode observer of eq. (25): error matrices, sampled behaviour, bounds."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vswt_observers.smo import (
    SlidingModeObserver,
    error_matrix_a0,
    lyapunov_certificate,
    quasi_sliding_band,
    reduced_error_matrix,
    switching_function,
)
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import Uncertainty

PERIOD = 0.01
PLANT_X0 = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]      # the paper's SMO test
OBSERVER_X0 = [0.06, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
GAIN = 0.1                                                 # K = alpha = 0.1
WIND = 7.0


@pytest.fixture(scope='module')
def nominal_run(model):
    """Run the paper's test without uncertainty, 20 s, default observer (held sgn)."""
    return run(model, 20.0)


@pytest.fixture(scope='module')
def uncertain_run(model):
    """Run the paper's test with friction and d(t), 12 s, default observer."""
    return run(model, 12.0, uncertainty=Uncertainty())


def openloop(t):
    """u1 = u2 = 0.5 sin(0.5 t) (deg, N m)."""
    return np.array([0.5 * math.sin(0.5 * t)] * 2)


def run(model, horizon, uncertainty=None, plant_x0=PLANT_X0, observer_x0=OBSERVER_X0,
        **observer_kwargs):
    """Plant and SMO side by side, sampled as in the node graph; arrays at t_k."""
    plant = PlantSimulator(model, plant_x0, uncertainty=uncertainty)
    obs = SlidingModeObserver(model, observer_x0, GAIN, GAIN, **observer_kwargs)
    n = int(round(horizon / PERIOD))
    x = np.empty((n + 1, 8))
    x_hat = np.empty((n + 1, 8))
    x[0] = plant.state
    x_hat[0] = obs.start(x[0, 0])
    for k in range(n):
        u = openloop(k * PERIOD)
        x[k + 1] = plant.advance(u, WIND, PERIOD, saturate=False)
        plant.time = (k + 1) * PERIOD
        x_hat[k + 1] = obs.advance(u, WIND, x[k + 1, 0], PERIOD)
    return PERIOD * np.arange(n + 1), x, x_hat


# -- matrices of eqs (27) and (32) ---------------------------------------------------------

def test_reduced_error_matrix_is_eq_32(model):
    m = model
    k = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8])
    r = k[1:] / k[0]
    printed = np.array([   # eq. (32) as printed, rows sigma_2..sigma_8
        [m.A22 - r[0] * m.A12, m.A23 - r[0] * m.A13, 0, 0, 0, 0, m.A28],
        [m.A32 - r[1] * m.A12, -r[1] * m.A13, 0, 0, 0, 0, 0],
        [-r[2] * m.A12, -r[2] * m.A13, 0, 1, 0, 0, 0],
        [-r[3] * m.A12, -r[3] * m.A13, m.A54, m.A55, 0, 0, 0],
        [-r[4] * m.A12, -r[4] * m.A13, 0, 0, 0, 1, 0],
        [-r[5] * m.A12, -r[5] * m.A13, 0, 0, m.A76, m.A77, 0],
        [-r[6] * m.A12, -r[6] * m.A13, 0, 0, 0, 0, m.A88],
    ])
    np.testing.assert_allclose(reduced_error_matrix(model, k), printed, rtol=1e-14, atol=0)


def test_reduced_error_matrix_is_hurwitz_for_the_papers_gains(model):
    eig = np.linalg.eigvals(reduced_error_matrix(model, GAIN))
    assert np.all(eig.real < 0.0), eig
    # -10 (generator), -1.496 +- 13.550j (drive train), -0.792 +- 0.384j (pitch),
    # -0.00239 +- 1.978j (tower: only its structural damping, the measurement misses it)
    expected = [-10.0, -1.49581 + 13.54978j, -1.49581 - 13.54978j, -0.792 + 0.38358j,
                -0.792 - 0.38358j, -0.0023905 + 1.97835j, -0.0023905 - 1.97835j]
    for e in expected:
        assert np.min(np.abs(eig - e)) < 1e-4, (e, eig)
    # the slowest error mode: time constant 1/0.00239 = 418 s
    assert 1.0 / -eig.real.max() == pytest.approx(418.3, rel=1e-3)
    # only the ratios K_i / K_1 matter
    np.testing.assert_allclose(reduced_error_matrix(model, 7.0),
                               reduced_error_matrix(model, GAIN), rtol=1e-14)


def test_on_the_surface_a_rotor_offset_maps_to_n_g_times_on_the_generator(model):
    # a residual innovation c drives rows 2..8 of eq. (27) with K s_eq from row 1:
    # sigma_bar' = A_bar sigma_bar + b c; its steady state is sigma_2 = N_g c
    a = model.state_matrix
    b = (a[1:, 0] - GAIN) - (a[0, 0] - GAIN)
    a_bar = reduced_error_matrix(model, GAIN)
    dc = -np.linalg.solve(a_bar, b)
    assert dc[0] == pytest.approx(model.params.gear_ratio, rel=1e-9)
    assert np.allclose(dc[1:], 0.0, atol=1e-12)
    # and far more at the drive-train error mode (13.5 rad/s)
    peak = abs(np.linalg.solve(13.5j * np.eye(7) - a_bar, b)[0])
    assert 700.0 < peak < 750.0


def test_lyapunov_certificate_of_eq_34(model):
    a_bar = reduced_error_matrix(model, GAIN)
    p, gamma_max = lyapunov_certificate(a_bar)
    # P is badly conditioned (cond 5.8e6, lambda_max 2.9e5): residual to 1e-5 only
    np.testing.assert_allclose(a_bar.T @ p + p @ a_bar, -np.eye(7), atol=1e-5)
    assert np.all(np.linalg.eigvalsh(p) > 0.0)
    # the lightly damped tower mode makes P large, so eq. (38) tolerates only
    # ||delta_bar|| <= 1.7e-6 ||sigma_bar||: the Lyapunov argument certifies almost nothing
    assert gamma_max == pytest.approx(1.71e-6, rel=1e-2)


def test_off_surface_matrix_a0_is_hurwitz(model):
    eig = np.linalg.eigvals(error_matrix_a0(model, GAIN))
    assert np.all(eig.real < 0.0), eig
    # alpha moves the rigid-body eigenvalue of A (0) to about -0.093
    assert np.min(np.abs(eig + 0.0934)) < 1e-3
    assert np.min(np.abs(np.linalg.eigvals(model.state_matrix))) < 1e-9


# -- the observer as a dynamical system ------------------------------------------------------

@settings(deadline=None)           # the first call may compile the kernel (cold cache)
@given(st.floats(-1e3, 1e3, allow_nan=False), st.floats(1e-6, 10.0))
def test_switching_function_is_odd_and_bounded(sigma, phi):
    for kind in ('sign', 'saturation'):
        s = switching_function(sigma, kind, phi)
        assert -1.0 <= s <= 1.0
        assert switching_function(-sigma, kind, phi) == -s
    assert switching_function(0.0) == 0.0
    assert switching_function(0.5 * phi, 'saturation', phi) == pytest.approx(0.5)


def test_dynamics_is_eq_25(model):
    obs = SlidingModeObserver(model, OBSERVER_X0, [0.1] * 8, [0.2] * 8)
    x_hat = np.array([1.1, 105.0, 2e-3, 0.01, 0.02, 1.0, 0.1, 2e4])
    u = np.array([1.5, 3e4])
    nominal = model.derivatives(0.0, x_hat, u, 8.0)       # f_hat + g u, no T_Fd
    np.testing.assert_allclose(obs.dynamics(0.0, x_hat, u, 8.0, y=x_hat[0]), nominal,
                               rtol=1e-12)
    sigma = 0.003
    np.testing.assert_allclose(obs.dynamics(0.0, x_hat, u, 8.0, y=x_hat[0] + sigma),
                               nominal + 0.1 * sigma + 0.2, rtol=1e-12)
    free = SlidingModeObserver(model, OBSERVER_X0, 0.1, 0.2, wind_input='free')
    np.testing.assert_allclose(free.dynamics(0.0, x_hat, u, 8.0, y=x_hat[0]),
                               model.derivatives(0.0, x_hat, u, 8.0 + x_hat[4]), rtol=1e-12)


def test_perfect_start_without_uncertainty_stays_on_the_plant_exactly(model):
    # sigma_1 = 0 at every sample, so the held injection is 0 and the observer takes the
    # very RK4 steps of the plant: the estimate is the plant state, bit for bit
    _, x, x_hat = run(model, 5.0, observer_x0=PLANT_X0)
    assert np.array_equal(x, x_hat)


def test_first_sample_sets_the_innovation(model):
    obs = SlidingModeObserver(model, OBSERVER_X0, GAIN, GAIN)
    obs.start(0.05)
    assert obs.innovation == pytest.approx(0.05 - 0.06)
    with pytest.raises(RuntimeError):
        SlidingModeObserver(model, OBSERVER_X0, GAIN, GAIN).advance([0, 0], 7.0, 0.05, PERIOD)


def test_sign_observer_enters_and_keeps_the_quasi_sliding_band(model, nominal_run):
    """The bound of :func:`quasi_sliding_band`, with its drift rho measured on the run.

    Over [t_k, t_k+1] the innovation obeys sigma_1_dot = phi - K_1 sgn(sigma_1(t_k)), phi =
    A11 sigma_1 + A12 sigma_2 + A13 sigma_3 + f~_1 - alpha_1 sigma_1(t_k) (no T_Fd here).
    If |phi| <= rho < K_1, |sigma_1(t_k)| reaches (K_1 + rho) T within
    (|sigma_1(0)| - (K_1 + rho) T) / ((K_1 - rho) T) periods and stays there; in
    particular it never exceeds 2 K_1 T = 2e-3 rad/s once reached.
    """
    t, x, x_hat = nominal_run
    sigma = x - x_hat
    m = model
    def fbar1(z):
        return m.nominal_dynamics(z.T, WIND)[0] - model.state_matrix[0] @ z.T
    phi = (m.A11 * sigma[:, 0] + m.A12 * sigma[:, 1] + m.A13 * sigma[:, 2]
           + fbar1(x) - fbar1(x_hat) - GAIN * sigma[:, 0])
    rho = 1.1 * np.max(np.abs(phi))     # 10 % for phi between the samples
    assert rho < GAIN                   # the sliding condition (29) holds with margin
    band = quasi_sliding_band(GAIN, rho, PERIOD)
    assert band < 2 * GAIN * PERIOD
    k_reach = math.ceil((abs(sigma[0, 0]) - band) / ((GAIN - rho) * PERIOD))
    assert np.all(np.abs(sigma[k_reach:, 0]) <= band)
    # before the band is reached |sigma_1| only decreases from sigma_1(0) = -0.01
    assert np.all(np.abs(sigma[:k_reach, 0]) <= abs(sigma[0, 0]) + 1e-15)
    # and after the drive-train transient the drift, hence the band, is far smaller
    late = t > 10.0
    rho_late = 1.1 * np.max(np.abs(phi[late]))
    assert np.all(np.abs(sigma[late, 0]) <= quasi_sliding_band(GAIN, rho_late, PERIOD))
    assert np.sqrt(np.mean(sigma[late, 0] ** 2)) < 0.6 * GAIN * PERIOD


def test_generator_speed_estimate_converges(nominal_run):
    t, x, x_hat = nominal_run
    err = np.abs(x[:, 1] - x_hat[:, 1])
    assert err[t < 1.0].max() > 1.0                    # the start-up transient is real
    assert err[t > 10.0].max() < 0.05                  # and over by 10 s
    assert np.abs(x[:, 2] - x_hat[:, 2])[t > 10.0].max() < 1e-3


def test_with_uncertainty_the_estimate_stays_bounded(uncertain_run, nominal_run):
    # d_1 = 0.1 sin(0.5 t) is as large as K_1 = 0.1: near its peaks sliding is lost for a
    # while, so the band 2 K_1 T is exceeded, but the estimate stays bounded and close
    t, x, x_hat = uncertain_run
    late = t > 6.0
    err = x[late] - x_hat[late]
    assert np.all(np.isfinite(x_hat))
    assert np.max(np.abs(err[:, 0])) < 5e-3
    def rms(e):
        return float(np.sqrt(np.mean(e ** 2)))
    tn, xn, xn_hat = nominal_run
    nominal_late = (tn > 6.0) & (tn <= t[-1])
    assert rms(err[:, 0]) > rms(xn[nominal_late, 0] - xn_hat[nominal_late, 0])
    assert rms(err[:, 1]) < 1.0


def test_interpolated_injection_chatters_on_the_substep(model):
    # sigma_1 re-evaluated at every RK4 stage: the band scales with the sub-step T/n
    t, x, x_hat = run(model, 8.0, injection='interpolated', substeps=10)
    late = t > 5.0
    assert np.max(np.abs(x[late, 0] - x_hat[late, 0])) < 2 * GAIN * PERIOD / 10 * 1.5


def test_saturation_trades_robustness_for_smoothness(model, uncertain_run):
    # without uncertainty a boundary layer removes the chattering ...
    t, x, x_hat = run(model, 12.0, switching='saturation', boundary_layer=0.002)
    late = t > 6.0
    assert np.max(np.abs(x[late, 0] - x_hat[late, 0])) < 1e-4
    # ... with the paper's d(t) (0.1 rad/s^2 on omega_r, as large as K_1) the layer lets
    # sigma_1 grow to where K_1 sigma_1 / phi balances it, while sgn keeps the band
    _, xs, xs_hat = run(model, 12.0, uncertainty=Uncertainty(), switching='saturation',
                        boundary_layer=0.002)
    _, xg, xg_hat = uncertain_run
    def rms(e):
        return float(np.sqrt(np.mean(e[late] ** 2)))
    assert rms(xs[:, 0] - xs_hat[:, 0]) > rms(xg[:, 0] - xg_hat[:, 0])


def test_too_thin_boundary_layer_is_rejected(model):
    obs = SlidingModeObserver(model, OBSERVER_X0, GAIN, GAIN, switching='saturation',
                              boundary_layer=1e-4)
    with pytest.raises(ValueError, match='boundary_layer'):
        obs.check_period(PERIOD)
    SlidingModeObserver(model, OBSERVER_X0, GAIN, GAIN, switching='saturation',
                        boundary_layer=1e-3).check_period(PERIOD)


def test_bad_arguments_are_rejected(model):
    for kwargs in ({'switching': 'tanh'}, {'injection': 'foh'}, {'wind_input': 'rel'},
                   {'substeps': 0}):
        with pytest.raises(ValueError):
            SlidingModeObserver(model, OBSERVER_X0, GAIN, GAIN, **kwargs)
    with pytest.raises(ValueError):
        SlidingModeObserver(model, [0.0] * 7, GAIN, GAIN)
    with pytest.raises(ValueError):
        reduced_error_matrix(model, [0.0] + [0.1] * 7)
    with pytest.raises(ValueError):
        quasi_sliding_band(0.1, 0.2, PERIOD)

"""QSMC of eqs (65)-(73) on the in-process model (true state, no observer).

Runs start from the paper's x0 = [1.26 0 ... 0] with its winds (Region II 4 sin(0.1 t) + 7,
Region III 7 sin(0.1 t) + 18 m/s) unless stated; parameters come from the variant files
the nodes read (config/variants/<variant>/qsmc[_region3].yaml).
"""

import math

import numpy as np
import pytest

from vswt_analysis.simulate import simulate_in_process
from vswt_common.parameters import from_parameters
from vswt_controller.qsmc import (
    QsmcController,
    QsmcParameters,
    settings_from_files,
    variant_files,
)
from vswt_controller.smc import PolynomialDifferentiator


def settings(variant, region, **overrides):
    return settings_from_files('qsmc', variant_files('qsmc', variant, region), overrides)


@pytest.fixture(scope='module')
def corrected2(params):
    return simulate_in_process(params, 'qsmc', 2, settings('corrected', 2), horizon=20.0)


@pytest.fixture(scope='module')
def literal2(params):
    return simulate_in_process(params, 'qsmc', 2, settings('literal', 2), horizon=20.0)


def within_limits(params, command):
    pitch, torque = command[:, 0], command[:, 1]
    return (np.all(pitch >= params.min_pitch_deg) and np.all(pitch <= params.max_pitch_deg)
            and np.all(np.abs(torque) <= params.max_generator_torque))


def test_variant_files_hold_the_paper_values():
    lit2, lit3 = settings('literal', 2), settings('literal', 3)
    assert (lit2.lam, lit2.lam_bar, lit2.switching_gain) == (50.0, 50.0, 15.0)
    assert (lit3.lam, lit3.lam_bar, lit3.switching_gain) == (80.0, 75.0, 81.0)
    for s in (lit2, lit3):
        assert (s.eta_a, s.eta_b, s.eta_c, s.rbf.rho) == (0.001, 0.001, 0.001, 0.1)
        assert (s.neurons_a, s.neurons_b, s.neurons_c) == (5, 10, 11)
        assert s.rbf.initial_weights == (0.1, 0.2) and s.reaching_gain == 0.0
    assert settings('corrected', 2).reaching_gain > 0.0
    assert QsmcParameters() == from_parameters(QsmcParameters, {})


def test_corrected_tracks_the_optimal_speed_in_region_two(corrected2):
    """RMS(omega_r - omega_opt) for t > 10 s below X = 1e-3 rad/s.

    X is a tenth of the paper's whole-run QSMC figure (0.0101 rad/s, Table 2) and
    about 800 times the residual of the sampled switching on the surface,
    K̄_r T / (λ̄ λ^2) = 15 * 0.01 / (50 * 2500) = 1.2e-6 rad/s (measured: 4e-6 rad/s).
    """
    m = corrected2.metrics
    assert m['rms_late'] < 1e-3
    assert m['max_late'] < 3e-3
    e = corrected2.rotor_speed - corrected2.reference
    assert abs(e[0]) > 0.2                            # the paper's start: 0.2 rad/s off
    assert np.all(np.abs(e[corrected2.time > 2.0]) < 1e-3)   # converged within 2 s


def test_literal_gains_do_not_converge_within_the_horizon(literal2):
    """dS̄/dt = -K̄_r sgn(S̄): from S̄ ~ 1.2e4 rad/s^4 reaching takes ~800 s at 15 rad/s^5."""
    t, sbar = literal2.time, literal2.surface
    e = literal2.rotor_speed - literal2.reference
    late = t > 5.0
    assert np.all(e[late] > 0.08)                     # still 0.09 rad/s off at 20 s
    assert np.all(sbar[late] > 1.0e4)                 # never reaches the surface
    rate = (sbar[np.searchsorted(t, 5.0)] - sbar[-1]) / (t[-1] - 5.0)
    assert 0.0 < rate < 2.0 * 15.0                    # at most ~K̄_r (+ RBFNN share) per s
    assert sbar[-1] / rate > 300.0                    # still hundreds of seconds to go
    assert literal2.metrics['rms_late'] > 0.05


def test_commands_respect_the_actuator_limits(params, corrected2, literal2):
    """|T_g,ref| <= 7.12656e4 N m, 0 <= theta_ref <= 25 deg, also for the literal Region III law.

    Also for the bang-bang literal Region III law; the integrator state is the clipped command
    (anti-windup).
    """
    lit3 = simulate_in_process(params, 'qsmc', 3, settings('literal', 3), horizon=8.0)
    for run in (corrected2, literal2, lit3):
        assert within_limits(params, run.command)
        law = run.controller
        assert law.lower[law.index] <= law.u[law.index] <= law.upper[law.index]
    pitch3 = lit3.command[:, 0]                        # K̄_r = 81: bang-bang 0 / 25 deg
    at = (pitch3 == params.min_pitch_deg) | (pitch3 == params.max_pitch_deg)
    assert np.mean(at) > 0.9
    # Region II start: the torque demand sits at the limit while the rotor is braked from
    # 0.2 rad/s above the reference (at +7.13e4 N m from t = 0.04 s, after three steps at
    # -7.13e4 N m while the generator, started at rest, spins up), and leaves it as soon
    # as the error allows (no windup beyond it)
    tq = corrected2.command[:, 1]
    at = np.abs(tq) >= params.max_generator_torque - 1e-6
    t = corrected2.time
    assert at[(t > 0.05) & (t < 0.5)].all() and not at[t > 1.0].any()
    assert corrected2.metrics['time_at_limit_s'] < 1.0


def test_integrator_is_clamped_not_wound_up(params):
    """A demand far beyond the limit moves the command to the limit and no further.

    And the first reversed step leaves it at once.
    """
    law = QsmcController(params, 2, settings('corrected', 2), 0.01)
    x, u = _steady(params, 7.0)
    law.step(0.0, x[0], x, 7.0)
    for k in range(50):                      # rotor far too fast: brake hard
        pitch, torque = law.step(0.01 * (k + 1), x[0] + 0.5, x, 7.0)
    assert torque == params.max_generator_torque and law.u[1] == torque
    pitch, torque = law.step(0.51, x[0] - 0.5, x, 7.0)   # too slow now
    assert torque < params.max_generator_torque
    assert pitch == 0.0


def _steady(params, v):
    from vswt_plant.model import TurbineModel
    return TurbineModel(params).steady_state(v)


@pytest.mark.slow
def test_region_three_tracks_where_rated_speed_is_reachable(params):
    """Wind 15 + 3 sin(0.1 t): RMS for t > 10 s below 1e-3 rad/s.

    12-18 m/s, inside the 10.75-21 m/s where rated torque is reachable at 1.26 rad/s within 0-25
    deg; measured 1.3e-5 rad/s; the start (pitch 0 deg at 15 m/s) costs 0.006 rad/s.
    """
    run = simulate_in_process(params, 'qsmc', 3, settings('corrected', 3), horizon=30.0,
                              wind=lambda t: 15.0 + 3.0 * math.sin(0.1 * t))
    assert run.metrics['rms_late'] < 1e-3
    assert within_limits(params, run.command)
    pitch = run.command[run.time > 10.0, 0]
    assert pitch.min() > 0.0 and pitch.max() < 25.0     # off the limits once settled


@pytest.mark.slow
def test_region_three_cannot_hold_rated_speed_above_21_ms(params):
    """Above 21 m/s even 25 deg leaves too much torque.

    The pitch sits at 25 deg and the rotor overspeeds (paper's wind, first 25 s: above 21 m/s from t
    = 4.4 s).
    """
    run = simulate_in_process(params, 'qsmc', 3, settings('corrected', 3), horizon=25.0)
    high = (run.wind > 22.0) & (run.time > 8.0)
    assert np.all(run.command[high, 0] == params.max_pitch_deg)
    assert np.all(run.rotor_speed[high] - 1.26 > 0.1)
    assert within_limits(params, run.command)


def test_eq_71_alone_cannot_control(params):
    """Υ̂ = Ŵ^T φ alone (eq. 71 literally, weights 0.1-0.2) does not control the rotor.

    Υ̂_a ~ +0.5 where the plant's ā = -2.9e-4 rad/s^4 per N m: wrong sign and 1e3 times too large,
    so the torque demand stays within 2 % of its range around zero and the rotor is not controlled.
    """
    run = simulate_in_process(params, 'qsmc', 2, settings('literal', 2, estimator='rbfnn'),
                              horizon=20.0)
    assert run.controller.diagnostics['upsilon_a'] > 0.0
    assert np.max(np.abs(run.command[:, 1])) < 0.02 * params.max_generator_torque
    assert run.metrics['max_late'] > 0.05


def test_weights_stay_within_the_bound_of_72_in_closed_loop(corrected2, literal2):
    for run in (corrected2, literal2):
        for which, net in run.controller.networks.items():
            assert run.weights[which].max() <= net.weight_bound() * (1 + 1e-12)
    # the start's large S̄ does move the weights (72), by far more than eta alone suggests
    assert literal2.metrics['max_weight_norm'] > 10.0


def test_polynomial_differentiator():
    T = 0.01
    diff = PolynomialDifferentiator(T, window=0.5, degree=4)
    for k in range(200):
        t = k * T
        out = diff.update(1.0 + 2.0 * t - 0.5 * t ** 2 + 0.1 * t ** 3 + 0.01 * t ** 4)
    t = 199 * T
    exact = [1.0 + 2.0 * t - 0.5 * t ** 2 + 0.1 * t ** 3 + 0.01 * t ** 4,
             2.0 - t + 0.3 * t ** 2 + 0.04 * t ** 3, -1.0 + 0.6 * t + 0.12 * t ** 2,
             0.6 + 0.24 * t, 0.24]
    assert out == pytest.approx(exact, rel=1e-6, abs=1e-6)
    diff = PolynomialDifferentiator(T, window=0.5, degree=4)
    for k in range(300):
        out = diff.update(4.0 * math.sin(0.1 * k * T) + 7.0)
    t = 299 * T
    assert out[1] == pytest.approx(0.4 * math.cos(0.1 * t), rel=1e-8)
    assert out[2] == pytest.approx(-0.04 * math.sin(0.1 * t), rel=1e-5)
    first = PolynomialDifferentiator(T).update(3.0)
    assert list(first) == [3.0, 0.0, 0.0, 0.0, 0.0]


def test_tracks_with_stand_in_estimates(params):
    """x̂ = x + (x̂0 - x0) e^(-t/1 s) from the paper's observer start x̂0 = [0.5 0 ... 0].

    The same bound after 10 s (measured 4e-6 rad/s; whole run 0.0080 against 0.0071).
    """
    run = simulate_in_process(params, 'qsmc', 2, settings('corrected', 2), horizon=20.0,
                              state_estimate='decaying')
    assert run.metrics['rms_late'] < 1e-3
    assert within_limits(params, run.command)

"""SMC of eqs (59)-(64) on the in-process model (true state, no observer).

Same setting as tests/unit/test_qsmc.py: the paper's x0 = [1.26 0 ... 0] and winds,
parameters from config/variants/<variant>/smc[_region3].yaml.
"""

import math

import numpy as np
import pytest

from vswt_analysis.simulate import simulate_in_process
from vswt_common.parameters import from_parameters
from vswt_controller.qsmc import settings_from_files, variant_files
from vswt_controller.smc import SmcController, SmcParameters


def settings(variant, region, **overrides):
    return settings_from_files('smc', variant_files('smc', variant, region), overrides)


@pytest.fixture(scope='module')
def corrected2(params):
    return simulate_in_process(params, 'smc', 2, settings('corrected', 2), horizon=20.0)


@pytest.fixture(scope='module')
def literal2(params):
    return simulate_in_process(params, 'smc', 2, settings('literal', 2), horizon=20.0)


def within_limits(params, command):
    pitch, torque = command[:, 0], command[:, 1]
    return (np.all(pitch >= params.min_pitch_deg) and np.all(pitch <= params.max_pitch_deg)
            and np.all(np.abs(torque) <= params.max_generator_torque))


def test_variant_files():
    lit2, lit3 = settings('literal', 2), settings('literal', 3)
    assert (lit2.lam, lit2.switching_gain, lit2.reaching_gain) == (50.0, 15.0, 0.0)
    assert (lit3.lam, lit3.switching_gain) == (80.0, 81.0)
    assert not hasattr(lit2, 'lam_bar')
    assert settings('corrected', 2).reaching_gain > 0.0
    assert SmcParameters() == from_parameters(SmcParameters, {})


def test_corrected_tracks_the_optimal_speed_in_region_two(corrected2):
    """RMS for t > 10 s below X = 1e-3 rad/s.

    A tenth of the paper's SMC figure (0.0115, Table 2) and ~15 times the sampled switching band K_r
    T / λ^2 = 6e-5 rad/s (measured 3e-5 rad/s).
    """
    assert corrected2.metrics['rms_late'] < 1e-3
    e = corrected2.rotor_speed - corrected2.reference
    assert np.all(np.abs(e[corrected2.time > 2.0]) < 1e-3)


def test_literal_reaches_the_surface_at_the_rate_k_r(literal2):
    """dS/dt = -K_r sgn(S) = -15 rad/s^4: S ~ 170 rad/s^3 at 5 s reaches 0 near 16 s."""
    t, s = literal2.time, literal2.surface
    i5, i15 = np.searchsorted(t, 5.0), np.searchsorted(t, 15.0)
    rate = (s[i5] - s[i15]) / (t[i15] - t[i5])
    assert rate == pytest.approx(15.0, rel=0.1)
    e = literal2.rotor_speed - literal2.reference
    assert e[np.searchsorted(t, 10.0)] > 0.02          # 10 s in: still 0.04 rad/s off
    assert abs(e[-1]) < 1e-3                           # converged before 20 s


def test_switching_torque_chatters_between_the_limits(params, corrected2):
    """u_r / Υ_a = K_r / |ā| = 15 / 2.9e-4 = 5.2e4 N m.

    The sampled sgn(S) flips the demand by about that much every step once on the surface (the
    chattering QSMC removes).
    """
    late = corrected2.time > 10.0
    tq = corrected2.command[late, 1]
    assert np.mean(np.abs(np.diff(tq))) > 2.0e4
    assert within_limits(params, corrected2.command)


def test_commands_respect_the_actuator_limits(params, literal2):
    lit3 = simulate_in_process(params, 'smc', 3, settings('literal', 3), horizon=8.0)
    for run in (literal2, lit3):
        assert within_limits(params, run.command)
    pitch = lit3.command[:, 0]                      # K_r = 81: bang-bang 0 / 25 deg
    assert np.mean((pitch == 0.0) | (pitch == 25.0)) > 0.9


@pytest.mark.slow
def test_region_three_tracks_where_rated_speed_is_reachable(params):
    run = simulate_in_process(params, 'smc', 3, settings('corrected', 3), horizon=30.0,
                              wind=lambda t: 15.0 + 3.0 * math.sin(0.1 * t))
    assert run.metrics['rms_late'] < 1e-3
    assert within_limits(params, run.command)


def test_step_is_eq_63(params):
    """One step by hand: u_c = (-b̄ + Z1d''' - 2λ ë - λ² ė - K_r sgn S) / ā (model only)."""
    from vswt_controller.normal_form import NormalForm
    from vswt_plant.model import TurbineModel
    s = SmcParameters(estimator='model', wind_rate_terms=False)
    law = SmcController(params, 2, s, 0.01)
    x, _ = TurbineModel(params).steady_state(7.0)
    x = x + np.array([0.01, 0.5, 1e-5, 0, 0, 0, 0, 300.0])
    _, torque = law.step(0.0, x[0], x, 7.0)
    t = NormalForm(params).evaluate(x, 7.0, [0.0, x[7]])
    r0 = 9.5 * 7.0 / 63.0
    e0, e1, e2 = x[0] - r0, t.z[1], t.z[2]
    S = e2 + 100.0 * e1 + 2500.0 * e0
    expected = (-t.b_bar(2) - 100.0 * e2 - 2500.0 * e1 - 15.0 * math.copysign(1, S)) / t.a_bar(2)
    assert torque == pytest.approx(min(max(expected, -7.12656e4), 7.12656e4), rel=1e-9)

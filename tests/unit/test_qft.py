"""The QFT comparators (86a)/(86b): scipy realisation, discretisation, limits, signs."""

import math

import numpy as np
import pytest
from scipy import signal

from vswt_controller.qft import (
    REGION2_DENOMINATOR,
    REGION2_NUMERATOR,
    REGION3_DENOMINATOR,
    REGION3_NUMERATOR,
    LtiFilter,
    QftController,
    QftParameters,
    speed_error,
)
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import TurbineModel

TFS = {'86a': (REGION2_NUMERATOR, REGION2_DENOMINATOR),
       '86b': (REGION3_NUMERATOR, REGION3_DENOMINATOR)}
OMEGAS = [1e-3, 0.01, 0.1, 0.5, 1.0, 1.468, 3.0, 10.0, 50.0]
T = 0.01


def tf_value(num, den, s):
    return np.polyval(num, s) / np.polyval(den, s)


def test_printed_coefficients():
    assert REGION2_NUMERATOR == (-9598.0, -4.804e5, -250.2)
    assert REGION2_DENOMINATOR == (1.0, 1.468, 0.0)
    assert REGION3_NUMERATOR == (-2.497e5, -2.971e6, -7855.0)
    assert REGION3_DENOMINATOR == (1.0, 1.118, 0.0)


@pytest.mark.parametrize('name', TFS)
def test_continuous_realisation_equals_transfer_function(name):
    num, den = TFS[name]
    f = LtiFilter(num, den, T)
    got = f.frequency_response(OMEGAS, discrete=False)
    want = tf_value(num, den, 1j * np.array(OMEGAS))
    np.testing.assert_allclose(got, want, rtol=1e-10)
    # and scipy's own evaluation of the printed transfer function agrees
    _, h = signal.freqs(num, den, worN=OMEGAS)
    np.testing.assert_allclose(got, h, rtol=1e-10)


@pytest.mark.parametrize('name, pole', [('86a', 1.468), ('86b', 1.118)])
def test_modal_form_is_integrator_plus_lag(name, pole):
    num, den = TFS[name]
    f = LtiFilter(num, den, T)
    A, B, C, D = f.continuous
    assert f.modal
    np.testing.assert_allclose(np.sort(np.diag(A)), [-pole, 0.0], atol=1e-12)
    assert np.count_nonzero(A - np.diag(np.diag(A))) == 0
    np.testing.assert_allclose(B.reshape(-1), 1.0)
    assert list(f.integrator_modes[np.argsort(np.diag(A))]) == [False, True]
    # C holds the residues of the partial fractions D + r0/s + r1/(s + p)
    r, p, k = signal.residue(num, den)
    order = np.argsort(np.diag(A))
    np.testing.assert_allclose(C.reshape(-1)[order], np.real(r[np.argsort(np.real(p))]),
                               rtol=1e-9)
    assert float(D.reshape(-1)[0]) == pytest.approx(num[0])
    if name == '86a':
        assert C.reshape(-1)[order][1] == pytest.approx(-250.2 / 1.468)     # r0
        assert C.reshape(-1)[order][0] / pole == pytest.approx(-3.175e5, rel=1e-3)


@pytest.mark.parametrize('name', TFS)
def test_bilinear_equals_prewarped_continuous_response(name):
    num, den = TFS[name]
    f = LtiFilter(num, den, T, method='bilinear')
    w = np.array([w for w in OMEGAS if w > 0.0])
    got = f.frequency_response(w)
    warped = 2.0 / T * np.tan(w * T / 2.0)
    np.testing.assert_allclose(got, tf_value(num, den, 1j * warped), rtol=1e-8)


@pytest.mark.parametrize('name', TFS)
def test_zoh_frequency_response_close_below_nyquist(name):
    num, den = TFS[name]
    f = LtiFilter(num, den, T, method='zoh')
    for w in (0.1, 1.0, 3.0, 10.0):
        got = f.frequency_response([w])[0]
        want = tf_value(num, den, 1j * w)
        # the zero-order hold costs about half a sample of delay: |error| ~ w T / 2
        assert abs(got - want) / abs(want) < w * T


@pytest.mark.parametrize('name', TFS)
def test_zoh_step_response_is_exact_at_the_samples(name):
    num, den = TFS[name]
    f = LtiFilter(num, den, T)
    n = 1000
    y = np.array([f.step(1.0) for _ in range(n)])
    t = np.arange(n) * T
    _, ys = signal.step((num, den), T=t)
    # analytic step response D + r0 t + (r1 / p)(1 - exp(-p t))
    r, p, _k = signal.residue(num, den)
    D = num[0]
    analytic = D + sum(np.real(ri) * (t if abs(pi) < 1e-12 else (np.exp(np.real(pi) * t) - 1.0)
                                      / np.real(pi)) for ri, pi in zip(r, p, strict=False))
    np.testing.assert_allclose(y, analytic, rtol=1e-9, atol=1e-9 * abs(D))
    np.testing.assert_allclose(y[1:], ys[1:], rtol=1e-6)


def test_filter_rejects_bad_input():
    with pytest.raises(ValueError, match='proper'):
        LtiFilter([1.0, 0.0, 0.0], [1.0, 1.0], T)
    with pytest.raises(ValueError, match='period'):
        LtiFilter([1.0], [1.0, 1.0], 0.0)
    with pytest.raises(ValueError, match='method'):
        LtiFilter([1.0], [1.0, 1.0], T, method='euler')
    f = LtiFilter([1.0], [1.0, 1.0], T)
    with pytest.raises(ValueError, match='finite'):
        f.step(float('nan'))


@pytest.mark.parametrize('anti_windup', ['clamp', 'none'])
def test_output_never_exceeds_the_limits(anti_windup):
    num, den = TFS['86a']
    f = LtiFilter(num, den, T, lower=-7.12656e4, upper=7.12656e4, anti_windup=anti_windup)
    rng = np.random.default_rng(1)
    t = np.arange(5000) * T
    errors = 0.5 * np.sin(0.1 * t) + rng.normal(0.0, 0.05, t.size)
    out = np.array([f.step(e) for e in errors])
    assert np.all(np.abs(out) <= 7.12656e4)
    assert np.any(np.abs(out) == 7.12656e4)


def test_clamp_holds_the_integrator_while_saturated():
    num, den = TFS['86a']
    lim = 7.12656e4
    clamp = LtiFilter(num, den, T, lower=-lim, upper=lim, anti_windup='clamp')
    free = LtiFilter(num, den, T, lower=-lim, upper=lim, anti_windup='none')
    i = int(np.flatnonzero(clamp.integrator_modes)[0])
    for _ in range(3000):            # 30 s of a large error: deep in saturation
        clamp.step(-1.0)
        free.step(-1.0)
    assert clamp.saturated and free.saturated
    held = clamp.state[i]
    for _ in range(1000):
        clamp.step(-1.0)
        free.step(-1.0)
    assert clamp.state[i] == held                       # not integrating any more
    assert free.state[i] == pytest.approx(-40.0, rel=1e-9)   # integral of -1 over 40 s
    # the stable lag mode is never held: both converged to the lagged error -1/1.468
    lag = 1 - i
    assert clamp.state[lag] == pytest.approx(free.state[lag], rel=1e-12)
    assert clamp.state[lag] == pytest.approx(-1.0 / 1.468, rel=1e-6)
    # when the error reverses, the clamped filter leaves the limit far sooner
    def steps_to_leave(f):
        for k in range(20000):
            if abs(f.step(0.05)) < lim:
                return k
        return 20000
    assert steps_to_leave(clamp) < steps_to_leave(free)


def test_speed_error_conventions():
    assert speed_error(1.3, 1.26, 'measured_minus_reference') == pytest.approx(0.04)
    assert speed_error(1.3, 1.26, 'reference_minus_measured') == pytest.approx(-0.04)
    assert speed_error(1.3, 1.26, 'reference_minus_measured', 'generator', 97.0) == \
        pytest.approx(-3.88)
    with pytest.raises(ValueError):
        speed_error(1.0, 1.0, 'up')
    with pytest.raises(ValueError):
        speed_error(1.0, 1.0, 'measured_minus_reference', 'nacelle')


def test_parameters_validate_and_map():
    q = QftParameters.from_mapping({'error': 'reference_minus_measured',
                                    'region2.numerator': [1, 2, 3]})
    assert q.region2_numerator == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match='unknown'):
        QftParameters.from_mapping({'gain': 1.0})
    with pytest.raises(ValueError, match='pitch_units'):
        QftParameters(pitch_units='grad')
    with pytest.raises(ValueError, match='region3.numerator = nan is invalid: must be finite'):
        QftParameters(region3_numerator=(1.0, float('nan')))
    with pytest.raises(ValueError, match='region2.denominator = \\(\\) is invalid'):
        QftParameters(region2_denominator=())


def test_region2_overspeed_signs(params):
    """Zero state, omega_r above omega_opt: the first command is D e (N m)."""
    v = 7.0
    w = params.optimal_tip_speed_ratio * v / params.rotor_radius + 0.01
    lit = QftController(params, 2, T, QftParameters(error='measured_minus_reference'))
    cor = QftController(params, 2, T, QftParameters(error='reference_minus_measured'))
    pitch, torque_lit = lit.step(w, v)
    assert pitch == params.min_pitch_deg
    assert torque_lit == pytest.approx(-9598.0 * 0.01, rel=1e-9)   # overspeed: less torque
    _, torque_cor = cor.step(w, v)
    assert torque_cor == pytest.approx(+9598.0 * 0.01, rel=1e-9)   # overspeed: more torque
    gen = QftController(params, 2, T, QftParameters(error='reference_minus_measured',
                                                    error_side='generator'))
    assert gen.step(w, v)[1] == pytest.approx(97.0 * torque_cor, rel=1e-9)
    with pytest.raises(ValueError, match='wind'):
        cor.step(w)


def test_region3_command_is_relay_like_in_degrees_and_radians(params):
    """(86b): 2.5e5 per rad/s at high frequency: 1e-3 rad/s of error saturates the pitch."""
    for units in ('deg', 'rad'):
        c = QftController(params, 3, T, QftParameters(error='reference_minus_measured',
                                                      pitch_units=units))
        pitch, torque = c.step(params.rated_rotor_speed + 1e-3)
        assert pitch == params.max_pitch_deg                     # overspeed: feather
        assert torque == pytest.approx(40680.17, abs=0.01)       # rated torque held
        c = QftController(params, 3, T, QftParameters(error='reference_minus_measured',
                                                      pitch_units=units))
        assert c.step(params.rated_rotor_speed - 1e-3)[0] == params.min_pitch_deg
    # unsaturated only below 25 / 2.497e5 = 1.0e-4 rad/s (deg) or 0.436 / 2.497e5 =
    # 1.7e-6 rad/s (rad) of error
    e = 1e-7
    for units, scale in (('deg', 1.0), ('rad', 180.0 / math.pi)):
        small = QftController(params, 3, T, QftParameters(error='reference_minus_measured',
                                                          pitch_units=units))
        pitch = small.step(params.rated_rotor_speed + e)[0]          # first sample: D e
        assert pitch == pytest.approx(2.497e5 * e * scale, rel=1e-6)


def _closed_loop(params, region, qft, horizon=60.0):
    model = TurbineModel(params)
    sim = PlantSimulator(model, [1.26, 0, 0, 0, 0, 0, 0, 0])
    c = QftController(params, region, T, qft)
    n = int(round(horizon / T))
    err = np.empty(n)
    for k in range(n):
        t = k * T
        v = 4 * math.sin(0.1 * t) + 7 if region == 2 else 7 * math.sin(0.1 * t) + 18
        w = sim.state[0]
        err[k] = w - c.reference(v)
        sim.advance(c.step(w, v), v, T)
        if abs(sim.state[0]) > 2.5:
            return err[:k + 1], True
    return err, False


@pytest.mark.slow
@pytest.mark.parametrize('region', [2, 3])
def test_only_reference_minus_measured_is_negative_feedback(params, region):
    """In-process closed loop on the paper's scenario: the printed-convention error runs away."""
    err, ran_away = _closed_loop(params, region, QftParameters(error='measured_minus_reference'))
    assert ran_away                          # omega_r passed 2.5 rad/s (twice rated)
    err, ran_away = _closed_loop(params, region, QftParameters(error='reference_minus_measured'))
    assert not ran_away
    late = err[1000:]
    assert np.sqrt(np.mean(late ** 2)) < 0.3

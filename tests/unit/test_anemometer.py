"""The nacelle anemometer (vswt_plant.anemometer): wake deficit, cup lag, sampling, noise."""

import math

import numpy as np
import pytest
import yaml

from vswt_common.config import ConfigError
from vswt_common.wind_measurement import default_wind_measurement_file
from vswt_plant.aero import power_coefficient, thrust_coefficient
from vswt_plant.anemometer import (
    NacelleAnemometer,
    induction_from_power,
    induction_from_thrust,
    load_anemometer_parameters,
    wake_factor,
)

PERIOD = 0.01


def sensor(params, **overrides):
    return NacelleAnemometer(load_anemometer_parameters(overrides=overrides), params, PERIOD)


def test_defaults_come_from_the_config_file():
    a = load_anemometer_parameters()
    assert a.distance_downstream == 5.0 and a.distance_constant == 3.0
    assert a.sample_rate == 4.0 and a.noise_std == 0.1
    assert a.induction_from == 'power_coefficient'


def test_momentum_theory_inductions():
    # Betz: a = 1/3 gives C_P = 16/27 and C_T = 8/9.
    assert induction_from_power(16.0 / 27.0) == pytest.approx(1.0 / 3.0, abs=1e-12)
    assert induction_from_thrust(8.0 / 9.0) == pytest.approx(1.0 / 3.0, abs=1e-12)
    for a in (0.01, 0.1, 0.2, 0.3):
        assert induction_from_power(4 * a * (1 - a) ** 2) == pytest.approx(a, abs=1e-12)
        assert induction_from_thrust(4 * a * (1 - a)) == pytest.approx(a, abs=1e-12)
    assert induction_from_power(-0.1) == 0.0 and induction_from_thrust(1.5) == 0.5


def test_wake_factor_between_rotor_plane_and_far_wake():
    assert wake_factor(0.0, 63.0) == 1.0
    assert wake_factor(5.0, 63.0) == pytest.approx(1.0 + 5.0 / math.sqrt(63.0 ** 2 + 25.0))
    assert 1.99 < wake_factor(1e4, 63.0) < 2.0


@pytest.mark.parametrize('induction_from', ['power_coefficient', 'thrust_coefficient'])
@pytest.mark.parametrize('wind, rotor_speed, pitch', [(8.0, 1.2, 0.0), (11.0, 1.26, 2.0),
                                                      (18.0, 1.26, 14.0)])
def test_gain_is_the_actuator_disc_deficit(params, induction_from, wind, rotor_speed, pitch):
    s = sensor(params, induction_from=induction_from, noise_std=0.0)
    lam = rotor_speed * params.rotor_radius / wind
    if induction_from == 'power_coefficient':
        cp = float(power_coefficient(lam, pitch))
        a = induction_from_power(cp)
        assert 4 * a * (1 - a) ** 2 == pytest.approx(cp, abs=1e-10)
    else:
        ct = float(thrust_coefficient(lam, pitch))
        a = induction_from_thrust(ct)
        assert 4 * a * (1 - a) == pytest.approx(ct, abs=1e-10)
    k = 1.0 + 5.0 / math.hypot(params.rotor_radius, 5.0)
    expected = wind * (1.0 - k * a)
    readings = [s.step(wind, rotor_speed, pitch) for _ in range(500)]
    assert readings[-1] == pytest.approx(expected, rel=1e-12)
    assert s.waked_wind(wind, rotor_speed, pitch) == pytest.approx(expected, rel=1e-12)


def test_default_deficit_at_the_optimum_is_about_a_quarter_of_the_wind(params):
    s = sensor(params, noise_std=0.0)
    v = 8.0
    w = 9.44 * v / params.rotor_radius          # near lambda* of eq. (3)
    ratio = s.waked_wind(v, w, 0.0) / v
    assert 0.73 < ratio < 0.75                  # a = 0.243, k = 1.079: 26 % below
    literal = sensor(params, induction_from='thrust_coefficient', noise_std=0.0)
    assert 0.98 < literal.waked_wind(v, w, 0.0) / v < 0.995


@pytest.mark.parametrize('v1, v2', [(6.0, 10.0), (14.0, 9.0)])
def test_lag_step_response_has_time_constant_distance_constant_over_speed(params, v1, v2):
    # Rotor at rest: no induction, the cups see the free wind; one reading per period.
    s = sensor(params, noise_std=0.0, sample_rate=1.0 / PERIOD)
    for _ in range(100):
        s.step(v1, 0.0, 0.0)
    out = np.array([s.step(v2, 0.0, 0.0) for _ in range(1000)])
    tau = 3.0 / v2
    t = PERIOD * np.arange(out.size)
    np.testing.assert_allclose(out, v2 + (v1 - v2) * np.exp(-t / tau), rtol=0, atol=1e-12)
    # The 63.2 % point of the step is reached one time constant after it.
    crossed = t[np.argmax(np.abs(out - v1) >= (1 - math.exp(-1)) * abs(v2 - v1))]
    assert crossed == pytest.approx(tau, abs=PERIOD)


def test_reading_is_held_between_samples(params):
    s = sensor(params, noise_std=0.0, sample_rate=4.0)
    assert s.every == 25
    winds = 8.0 + np.sin(0.5 * np.arange(400) * PERIOD)
    out = np.array([s.step(v, 0.0, 0.0) for v in winds])
    changes = np.flatnonzero(np.diff(out)) + 1
    assert changes.size > 10 and np.all(changes % 25 == 0)


def test_noise_statistics_match_the_parameters(params):
    std = 0.3
    s = sensor(params, noise_std=std, sample_rate=1.0 / PERIOD, seed=7)
    v = 12.0
    out = np.array([s.step(v, 0.0, 0.0) for _ in range(20000)])
    n = out.size
    assert abs(out.mean() - v) < 4 * std / math.sqrt(n)
    assert abs(out.std(ddof=1) / std - 1.0) < 4 / math.sqrt(2 * n)
    # Independent readings: lag-1 autocorrelation within sampling error of 0.
    e = out - out.mean()
    assert abs(np.dot(e[1:], e[:-1]) / np.dot(e, e)) < 4 / math.sqrt(n)
    again = sensor(params, noise_std=std, sample_rate=1.0 / PERIOD, seed=7)
    np.testing.assert_array_equal(out, [again.step(v, 0.0, 0.0) for _ in range(n)])
    other = sensor(params, noise_std=std, sample_rate=1.0 / PERIOD, seed=8)
    assert not np.array_equal(out[:100], [other.step(v, 0.0, 0.0) for _ in range(100)])


def test_noise_per_held_sample(params):
    s = sensor(params, noise_std=0.2, sample_rate=4.0, seed=3)
    out = np.array([s.step(10.0, 0.0, 0.0) for _ in range(25 * 4000)])
    samples = out[::25]
    assert np.all(out.reshape(-1, 25) == samples[:, None])
    assert abs(samples.std(ddof=1) / 0.2 - 1.0) < 4 / math.sqrt(2 * samples.size)


def test_reading_is_never_negative(params):
    s = sensor(params, noise_std=1.0, sample_rate=1.0 / PERIOD)
    out = np.array([s.step(0.2, 0.0, 0.0) for _ in range(2000)])
    assert out.min() == 0.0 and out.max() > 0.2


@pytest.mark.parametrize('key, value, text', [
    ('distance_constant', 0.0, 'distance_constant'), ('noise_std', -0.1, 'noise_std'),
    ('sample_rate', float('nan'), 'sample_rate'), ('seed', -1, 'seed'),
    ('induction_from', 'lidar', 'induction_from')])
def test_bad_parameters_name_the_key(key, value, text):
    with pytest.raises(ValueError, match=text):
        load_anemometer_parameters(overrides={key: value})


def test_unknown_and_missing_keys(tmp_path):
    with pytest.raises(ConfigError, match="unknown parameter 'anemometer.gain' for node "
                       "'anemometer'"):
        load_anemometer_parameters(overrides={'gain': 1.0})
    data = yaml.safe_load(default_wind_measurement_file().read_text(encoding='utf-8'))
    del data['anemometer']['ros__parameters']['anemometer']['seed']
    short = tmp_path / 'wind_measurement.yaml'
    short.write_text(yaml.safe_dump(data), encoding='utf-8')
    with pytest.raises(ConfigError, match="required parameter 'anemometer.seed' is missing"):
        load_anemometer_parameters(short)


def test_sample_rate_must_divide_the_period(params):
    with pytest.raises(ValueError, match='whole number of control periods'):
        sensor(params, sample_rate=3.0)

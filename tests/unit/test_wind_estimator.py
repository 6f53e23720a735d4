"""The wind-speed EKF (vswt_observers.wind_estimator) on the in-process plant, ROS-free."""

import math

import numpy as np
import pytest

from vswt_common.config import ConfigError
from vswt_controller.pi import PiController, PiParameters
from vswt_controller.swtc import SwtcParameters, swtc_command
from vswt_observers.wind_estimator import (
    WindSpeedEstimator,
    load_wind_estimator_parameters,
    power_coefficient_and_slope,
)
from vswt_plant.aero import aerodynamic_torque, power_coefficient
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import TurbineModel

PERIOD = 0.01


def closed_loop(params, wind, region, horizon, **overrides):
    """Plant + the paper's law of the region (corrected variant) + the estimator.

    Returns (t, free wind, relative wind v_w - d(xi)/dt of eq. (14), estimate); the law
    never sees the estimate.
    """
    sim = PlantSimulator(TurbineModel(params), [1.26, 1.26 * params.gear_ratio, 0, 0, 0, 0,
                                                 0, 0])
    est = WindSpeedEstimator(load_wind_estimator_parameters(overrides=overrides), params,
                             PERIOD)
    if region == 3:
        pi = PiController(params, PERIOD, PiParameters(error='reference_minus_measured',
                                                       output_units='rad'))

        def law(w):
            return pi.step(w)
    else:
        swtc = SwtcParameters(torque_side='generator')

        def law(w):
            return swtc_command(w, params, swtc)
    n = int(round(horizon / PERIOD))
    out = np.empty((n, 4))
    u = None
    for k in range(n):
        t = k * PERIOD
        w = float(sim.state[0])
        v_hat = est.step(w) if u is None else est.step(w, *u)
        u = tuple(float(c) for c in law(w))
        v = wind(t)
        out[k] = t, v, v - float(sim.state[4]), v_hat
        sim.advance(u, v, PERIOD)
    return out[:, 0], out[:, 1], out[:, 2], out[:, 3]


def test_defaults_come_from_the_config_file():
    e = load_wind_estimator_parameters()
    assert e.turbulence_length_scale_radii == 6.0 and e.turbulence_intensity == 0.18
    assert e.initial_variances == (0.01, 0.01, 1.0) and e.actuator_model is True


def test_cp_slope_is_eq3_and_its_derivative():
    for lam, pitch in ((4.0, 0.0), (9.4, 0.0), (7.0, 10.0), (5.0, 20.0)):
        cp, slope = power_coefficient_and_slope(lam, pitch)
        assert cp == pytest.approx(float(power_coefficient(lam, pitch)), abs=1e-14)
        h = 1e-6
        numeric = (float(power_coefficient(lam + h, pitch))
                   - float(power_coefficient(lam - h, pitch))) / (2 * h)
        assert slope == pytest.approx(numeric, rel=1e-7, abs=1e-9)


def test_torque_and_partials_match_the_plant_aerodynamics(params):
    est = WindSpeedEstimator(load_wind_estimator_parameters(), params, PERIOD)
    for w, v, pitch in ((1.2, 8.0, 0.0), (1.26, 14.0, 8.0), (1.3, 20.0, 16.0)):
        torque, d_omega, d_wind = est.aerodynamic_torque(w, v, pitch)

        def plant(w_, v_, pitch=pitch):
            return float(aerodynamic_torque(w_, v_, pitch, params.rotor_radius,
                                            params.air_density))
        assert torque == pytest.approx(plant(w, v), rel=1e-12)
        hw, hv = 1e-6, 1e-5
        assert d_omega == pytest.approx((plant(w + hw, v) - plant(w - hw, v)) / (2 * hw),
                                        rel=1e-5)
        assert d_wind == pytest.approx((plant(w, v + hv) - plant(w, v - hv)) / (2 * hv),
                                       rel=1e-5)


# One case per region runs in `make test-unit`; the rest of each sweep (about 1 s of
# closed-loop simulation each) is marked slow and runs in `make test`.
SLOW = pytest.mark.slow


@pytest.mark.parametrize('speed, region, band', [pytest.param(7.0, 2, 0.1, marks=SLOW),
                                                 (9.0, 2, 0.1), (14.0, 3, 0.3),
                                                 pytest.param(18.0, 3, 0.3, marks=SLOW)])
def test_converges_on_a_constant_wind(params, speed, region, band):
    # Starts at the configured 10.77 m/s; within `band` after 3 s and for the rest of the
    # run (Region III: the tower's fore-aft swing, eq. 14, moves the relative wind the
    # rotor feels by up to 0.2 m/s while the PI loop settles).
    t, v, _, v_hat = closed_loop(params, lambda _t: speed, region, 20.0)
    assert abs(v_hat[0] - 10.77) < 1e-9
    late = t >= 3.0
    assert np.max(np.abs(v_hat[late] - v[late])) < band
    assert abs(np.mean(v_hat[t >= 10.0] - speed)) < 0.05


@pytest.mark.parametrize('v1, v2, region, settle', [
    (8.0, 9.0, 2, 2.5), pytest.param(6.0, 8.0, 2, 2.5, marks=SLOW),
    pytest.param(7.0, 5.0, 2, 6.0, marks=SLOW), (14.0, 16.0, 3, 2.0),
    pytest.param(18.0, 16.0, 3, 2.0, marks=SLOW), pytest.param(20.0, 22.0, 3, 2.0, marks=SLOW)])
def test_follows_a_step_within_its_stated_time(params, v1, v2, region, settle):
    # docs/wind_measurement.md: within 10 % of the step 2.5 s after it in Region II (6 s for
    # the step down to 5 m/s, where the rotor's torque is weak in the wind) and 2 s after it
    # in Region III, against the relative wind the rotor feels (eq. 14; the tower's swing
    # after the thrust step is not wind).
    t_step = 15.0
    t, _, v_rel, v_hat = closed_loop(params, lambda t_: v1 if t_ < t_step else v2, region,
                                     t_step + settle + 4.0)
    after = t >= t_step + settle
    assert np.max(np.abs(v_hat[after] - v_rel[after])) < 0.1 * abs(v2 - v1)
    just_after = (t >= t_step) & (t < t_step + 0.1)
    assert np.max(np.abs(v_hat[just_after] - v2)) > 0.5 * abs(v2 - v1)   # it did lag


@pytest.mark.slow
def test_rosco_noise_setting_is_slower(params):
    # The sweep of docs/wind_measurement.md in one point: ROSCO's R_m = 0.02 follows a step
    # more slowly than the configured 1e-5.
    def settle(**overrides):
        t, v, _, v_hat = closed_loop(params, lambda t_: 8.0 if t_ < 10.0 else 9.0, 2, 20.0,
                                     **overrides)
        bad = (t >= 10.0) & (np.abs(v_hat - v) > 0.1)
        return t[bad].max() - 10.0
    assert settle(measurement_noise=0.02) > 2.0 * settle()


def test_first_step_takes_only_the_measurement_and_later_steps_need_the_command(params):
    est = WindSpeedEstimator(load_wind_estimator_parameters(), params, PERIOD)
    est.step(1.1)
    assert est.state[0] == 1.1
    with pytest.raises(ValueError, match='command of the last period'):
        est.step(1.1)
    with pytest.raises(ValueError, match='finite'):
        est.step(math.nan, 0.0, 0.0)


@pytest.mark.parametrize('key, value', [('measurement_noise', 0.0),
                                        ('turbulence_intensity', -1.0),
                                        ('initial_variances', [1.0, 2.0]),
                                        ('actuator_model', 'yes'),
                                        ('initial_wind_speed', math.inf)])
def test_bad_parameters_name_the_key(key, value):
    with pytest.raises(ValueError, match=f'wind_estimator.{key}'):
        load_wind_estimator_parameters(overrides={key: value})


def test_unknown_keys():
    with pytest.raises(ConfigError, match="unknown parameter 'wind_estimator.wind' for node "
                       "'wind_estimator'"):
        load_wind_estimator_parameters(overrides={'wind': 1.0})

"""The rotor-speed reference of each region (vswt_common.reference), used by reports and live."""

import numpy as np
import pytest

from vswt_common.reference import reference_rotor_speed


def test_region2_is_eq24_uncapped(params):
    wind = np.array([3.0, 7.0, 11.0])
    expected = params.optimal_tip_speed_ratio * wind / params.rotor_radius
    got = reference_rotor_speed(wind, 2, params)
    assert got == pytest.approx(expected, rel=1e-15)
    assert got[-1] > params.rated_rotor_speed      # the paper's Region II goes above rated
    assert isinstance(reference_rotor_speed(7.0, 2, params), float)


def test_region3_is_rated_whatever_the_wind(params):
    assert reference_rotor_speed(20.0, 3, params) == params.rated_rotor_speed
    got = reference_rotor_speed(np.array([12.0, 18.0, 25.0]), 3, params)
    assert got.shape == (3,) and np.all(got == params.rated_rotor_speed)


def test_other_regions_are_refused(params):
    with pytest.raises(ValueError, match='region 4'):
        reference_rotor_speed(7.0, 4, params)


@pytest.mark.parametrize('region', [2, 3])
def test_tracking_metrics_score_against_it(params, region):
    from vswt_analysis.metrics import tracking_metrics
    from vswt_analysis.series import Series
    from vswt_common import topics
    t = np.arange(2000) * 0.01
    wind = 7.0 + np.sin(0.1 * t) + 8.0 * (region == 3)
    offset = 0.01 * np.cos(t)                     # omega_r - omega_ref, known
    omega = reference_rotor_speed(wind, region, params) + offset
    stamps = np.round(t * 1e9).astype(np.int64)
    zeros = np.zeros_like(t)
    series = {topics.ROTOR_SPEED: Series(stamps, {'rotor_speed': omega}),
              topics.PLANT_STATE: Series(stamps, {'wind_speed': wind,
                                                  'electrical_power': zeros}),
              topics.COMMAND: Series(stamps, {'generator_torque_ref': zeros,
                                              'pitch_ref_deg': zeros})}
    m = tracking_metrics(series, params, region)
    assert m['rms_tracking_error'] == pytest.approx(np.sqrt(np.mean(offset ** 2)), rel=1e-9)

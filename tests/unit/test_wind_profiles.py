"""Tests of the wind speed profiles."""

import math

import pytest

from vswt_wind.profiles import (
    PROFILES,
    ConstantWind,
    CsvWind,
    RampWind,
    SinusoidWind,
    StepWind,
    make_profile,
)


@pytest.mark.parametrize('name, mapping, t, expected', [
    ('constant', {'speed': 7.5}, 123.0, 7.5),
    ('step', {'initial_speed': 7.0, 'final_speed': 9.0, 'step_time': 10.0}, 9.999, 7.0),
    ('step', {'initial_speed': 7.0, 'final_speed': 9.0, 'step_time': 10.0}, 10.0, 9.0),
    ('ramp', {'start_speed': 5.0, 'end_speed': 11.0, 'start_time': 10.0, 'end_time': 70.0},
     0.0, 5.0),
    ('ramp', {'start_speed': 5.0, 'end_speed': 11.0, 'start_time': 10.0, 'end_time': 70.0},
     40.0, 8.0),
    ('ramp', {'start_speed': 5.0, 'end_speed': 11.0, 'start_time': 10.0, 'end_time': 70.0},
     100.0, 11.0),
    ('ramp', {'start_speed': 11.0, 'end_speed': 5.0, 'start_time': 0.0, 'end_time': 6.0},
     1.5, 9.5),
    # the paper's Region II and III winds, at their peaks
    ('sinusoid', {'mean': 7.0, 'amplitude': 4.0, 'frequency': 0.1, 'phase': 0.0},
     5 * math.pi, 11.0),
    ('sinusoid', {'mean': 18.0, 'amplitude': 7.0, 'frequency': 0.1, 'phase': 0.0},
     15 * math.pi, 11.0),
    ('sinusoid', {'mean': 18.0, 'amplitude': 7.0, 'frequency': 0.1, 'phase': math.pi / 2},
     0.0, 25.0),
])
def test_profile_values(name, mapping, t, expected):
    assert make_profile(name, mapping)(t) == pytest.approx(expected, abs=1e-12)


def test_paper_region_two_wind_formula():
    wind = SinusoidWind(mean=7.0, amplitude=4.0, frequency=0.1, phase=0.0)
    for t in (0.0, 3.3, 17.0, 99.9):
        assert wind(t) == pytest.approx(4 * math.sin(0.1 * t) + 7)


def test_profiles_return_floats():
    for profile in (ConstantWind(3), StepWind(1, 2, 0), RampWind(1, 2, 0, 1),
                    SinusoidWind(5, 1, 1, 0)):
        assert type(profile(0.5)) is float


def test_make_profile_unknown_name_lists_known():
    with pytest.raises(ValueError) as info:
        make_profile('gust', {})
    assert "'gust'" in str(info.value)
    assert all(name in str(info.value) for name in PROFILES)


def test_unknown_key_named_and_known_listed():
    with pytest.raises(ValueError) as info:
        make_profile('constant', {'speed': 7.0, 'sped': 8.0})
    assert 'sped' in str(info.value) and 'speed' in str(info.value)


def test_missing_key_named():
    with pytest.raises(ValueError, match='missing parameter.*step_time'):
        make_profile('step', {'initial_speed': 7.0, 'final_speed': 9.0})


@pytest.mark.parametrize('name, mapping, fragment', [
    ('constant', {'speed': -1.0}, 'constant.speed = -1'),
    ('step', {'initial_speed': 7.0, 'final_speed': -9.0, 'step_time': 1.0}, 'final_speed'),
    ('ramp', {'start_speed': -5.0, 'end_speed': 11.0, 'start_time': 0.0, 'end_time': 1.0},
     'start_speed'),
    ('sinusoid', {'mean': 3.0, 'amplitude': 4.0, 'frequency': 0.1, 'phase': 0.0}, 'negative'),
    ('sinusoid', {'mean': 3.0, 'amplitude': -4.0, 'frequency': 0.1, 'phase': 0.0}, 'negative'),
])
def test_negative_wind_rejected(name, mapping, fragment):
    with pytest.raises(ValueError, match=fragment):
        make_profile(name, mapping)


@pytest.mark.parametrize('name, mapping, fragment', [
    ('constant', {'speed': float('nan')}, 'speed'),
    ('constant', {'speed': '7'}, 'speed'),
    ('step', {'initial_speed': 7.0, 'final_speed': 9.0, 'step_time': float('inf')}, 'step_time'),
    ('ramp', {'start_speed': 5.0, 'end_speed': 11.0, 'start_time': 5.0, 'end_time': 5.0},
     'end_time'),
    ('sinusoid', {'mean': 7.0, 'amplitude': 4.0, 'frequency': True, 'phase': 0.0}, 'frequency'),
])
def test_bad_numbers_rejected(name, mapping, fragment):
    with pytest.raises(ValueError, match=fragment):
        make_profile(name, mapping)


def write_csv(tmp_path, text, name='wind.csv'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_interpolates_and_holds(tmp_path):
    path = write_csv(tmp_path, 'time,wind_speed\n0,5\n10,7\n20,6\n')
    wind = make_profile('csv', {'file': str(path)})
    assert wind(-5.0) == 5.0
    assert wind(0.0) == 5.0
    assert wind(5.0) == pytest.approx(6.0)
    assert wind(10.0) == pytest.approx(7.0)
    assert wind(15.0) == pytest.approx(6.5)
    assert wind(99.0) == 6.0
    assert wind.times == (0.0, 10.0, 20.0)


def test_csv_single_sample_is_constant(tmp_path):
    wind = CsvWind(str(write_csv(tmp_path, 'time, wind_speed\n3.0, 8.0\n\n')))
    assert wind(0.0) == wind(100.0) == 8.0


@pytest.mark.parametrize('text, fragment', [
    ('t,v\n0,5\n', 'bad header'),
    ('time,wind_speed,extra\n0,5,1\n', 'bad header'),
    ('', 'empty'),
    ('time,wind_speed\n', 'no samples'),
    ('time,wind_speed\n0,5\n0,6\n', 'strictly increasing'),
    ('time,wind_speed\n0,5\n2,6\n1,7\n', 'wind.csv:4'),
    ('time,wind_speed\n0,nan\n', 'NaN'),
    ('time,wind_speed\n0,-1\n', 'negative'),
    ('time,wind_speed\n0,abc\n', 'not numbers'),
    ('time,wind_speed\n0\n', 'expected 2 values'),
])
def test_csv_errors(tmp_path, text, fragment):
    path = write_csv(tmp_path, text)
    with pytest.raises(ValueError) as info:
        make_profile('csv', {'file': str(path)})
    assert fragment in str(info.value)
    assert 'wind.csv' in str(info.value)


def test_csv_missing_file(tmp_path):
    with pytest.raises(ValueError, match='nothere.csv'):
        make_profile('csv', {'file': str(tmp_path / 'nothere.csv')})


def test_csv_empty_file_name():
    with pytest.raises(ValueError, match='csv.file'):
        make_profile('csv', {'file': ''})


def test_profile_parameters_match_wind_node_schema():
    """The wind node passes exactly the ``<profile>.*`` parameters of its schema."""
    from vswt_common import schemas
    declared = {}
    for param in schemas.WIND:
        if '.' in param.name:
            profile, key = param.name.split('.', 1)
            declared.setdefault(profile, set()).add(key)
    assert set(schemas.WIND_PROFILES) == set(PROFILES)
    for name, cls in PROFILES.items():
        assert declared[name] == {f for f in cls.__dataclass_fields__
                                  if f not in cls.context}, name

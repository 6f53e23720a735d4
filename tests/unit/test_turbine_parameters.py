"""Tests of the turbine parameter file and its validation."""

import math
from pathlib import Path

import pytest
import yaml

from vswt_common.turbine import (
    PARAMETER_UNITS,
    TurbineParameters,
    default_turbine_file,
    load_turbine_parameters,
)

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config' / 'turbine.yaml'

# Table A1 and the limits stated in the paper's text
PAPER_VALUES = {
    'air_density': 1.225, 'rotor_radius': 63.0, 'hub_height': 90.0, 'nominal_power': 5e6,
    'gear_ratio': 97.0, 'rated_rotor_speed': 1.26, 'rated_generator_speed': 122.91,
    'min_generator_speed': 70.16, 'rotor_inertia': 5.9154e7, 'generator_inertia': 500.0,
    'shaft_stiffness': 8.7354e8, 'shaft_damping': 8.3478e7, 'tower_mass': 4.2278e5,
    'tower_stiffness': 1.6547e6, 'tower_damping': 2.0213e3, 'pitch_natural_frequency': 0.88,
    'pitch_damping_ratio': 0.9, 'generator_time_constant': 0.1,
    'max_generator_torque': 7.12656e4, 'min_pitch_deg': 0.0, 'max_pitch_deg': 25.0,
    'optimal_tip_speed_ratio': 9.5, 'max_power_coefficient': 0.55,
}


@pytest.fixture(scope='module')
def params():
    return load_turbine_parameters(CONFIG)


@pytest.fixture
def mapping(params):
    return params.to_mapping()


def raw_section(path=CONFIG):
    return yaml.safe_load(path.read_text())['/**']['ros__parameters']['turbine']


def write_params(tmp_path, section, name='turbine.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'turbine': section}}}))
    return path


@pytest.mark.parametrize('key, value', sorted(PAPER_VALUES.items()))
def test_config_matches_paper(params, key, value):
    assert getattr(params, key) == pytest.approx(value, rel=1e-12)


def test_config_has_every_field_and_only_fields():
    assert set(raw_section()) == set(TurbineParameters.keys()) == set(PARAMETER_UNITS)


def test_config_values_are_yaml_floats():
    # ROS 2 types "97" as an integer parameter and PyYAML reads "5e6" as a string:
    # every value must be written as a float literal.
    section = raw_section()
    not_float = {k: type(v).__name__ for k, v in section.items() if type(v) is not float}
    assert not_float == {}


def test_aero_guard_is_small_and_positive(params):
    assert 0.0 < params.min_rotor_speed_for_aero <= 0.05


def test_rated_generator_torque(params):
    assert params.rated_generator_torque == pytest.approx(40680.17, abs=0.01)


def test_optimal_gain_rotor_side(params):
    expected = 0.5 * math.pi * 1.225 * 63.0 ** 5 * 0.55 / 9.5 ** 3
    assert params.optimal_gain_k_opt == pytest.approx(expected, rel=1e-12)
    assert params.optimal_gain_k_opt == pytest.approx(1.22504e6, rel=1e-5)


def test_referred_generator_inertia(params):
    assert params.referred_generator_inertia == pytest.approx(500.0 * 97.0 ** 2)


def test_parameters_are_frozen(params):
    with pytest.raises(AttributeError):
        params.rotor_radius = 1.0


@pytest.mark.parametrize('key, value, fragment', [
    ('rotor_inertia', -5, 'turbine.rotor_inertia = -5 is invalid: must be > 0 [kg m^2]'),
    ('rotor_inertia', 0.0, 'turbine.rotor_inertia = 0 is invalid: must be > 0'),
    ('shaft_stiffness', float('nan'), 'turbine.shaft_stiffness'),
    ('tower_mass', float('inf'), 'turbine.tower_mass'),
    ('air_density', '1.225', 'turbine.air_density'),
    ('gear_ratio', True, 'turbine.gear_ratio'),
    ('gear_ratio', None, 'turbine.gear_ratio'),
    ('min_pitch_deg', -1.0, 'turbine.min_pitch_deg = -1 is invalid: must be >= 0'),
    ('max_pitch_deg', 0.0, 'turbine.max_pitch_deg = 0 is invalid: must be > '
                           'turbine.min_pitch_deg'),
    ('max_power_coefficient', 0.6, 'turbine.max_power_coefficient = 0.6 is invalid'),
    ('min_generator_speed', 130.0, 'turbine.min_generator_speed = 130 is invalid'),
    ('generator_time_constant', -0.1, 'turbine.generator_time_constant = -0.1 is invalid'),
])
def test_bad_value_names_key_value_and_range(mapping, key, value, fragment):
    mapping[key] = value
    with pytest.raises(ValueError) as info:
        TurbineParameters.from_mapping(mapping)
    assert fragment in str(info.value)


def test_unknown_key_is_named_and_known_keys_listed(mapping):
    mapping['rotor_radus'] = 63.0
    with pytest.raises(ValueError) as info:
        TurbineParameters.from_mapping(mapping)
    message = str(info.value)
    assert 'rotor_radus' in message
    assert all(key in message for key in TurbineParameters.keys())  # noqa: SIM118 (a classmethod)


def test_missing_key_is_named(mapping):
    del mapping['tower_damping']
    with pytest.raises(ValueError, match=r'missing .*turbine\.tower_damping'):
        TurbineParameters.from_mapping(mapping)


def test_integers_are_accepted_as_floats(mapping):
    mapping['gear_ratio'] = 97
    params = TurbineParameters.from_mapping(mapping)
    assert type(params.gear_ratio) is float and params.gear_ratio == 97.0


def test_replace_validates(params):
    assert params.replace(rotor_radius=60.0).rotor_radius == 60.0
    with pytest.raises(ValueError, match='turbine.rotor_radius'):
        params.replace(rotor_radius=-1.0)
    with pytest.raises(ValueError, match='radius_of_rotor'):
        params.replace(radius_of_rotor=1.0)


def test_load_missing_file_names_it(tmp_path):
    path = tmp_path / 'nope.yaml'
    with pytest.raises(ValueError, match='nope.yaml'):
        load_turbine_parameters(path)


def test_load_wrong_layout_names_file_and_section(tmp_path):
    path = tmp_path / 'flat.yaml'
    path.write_text(yaml.safe_dump({'turbine': PAPER_VALUES}))
    with pytest.raises(ValueError) as info:
        load_turbine_parameters(path)
    assert 'flat.yaml' in str(info.value) and "'/**'" in str(info.value)


def test_load_not_yaml_names_file(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('/**:\n  ros__parameters: [unclosed\n')
    with pytest.raises(ValueError, match='broken.yaml'):
        load_turbine_parameters(path)


def test_load_bad_value_names_file_and_key(tmp_path, mapping):
    mapping['rotor_inertia'] = -5.0
    path = write_params(tmp_path, mapping, 'neg.yaml')
    with pytest.raises(ValueError) as info:
        load_turbine_parameters(path)
    assert 'neg.yaml' in str(info.value)
    assert 'turbine.rotor_inertia = -5 is invalid' in str(info.value)


def test_load_round_trip(tmp_path, params):
    path = write_params(tmp_path, params.to_mapping())
    assert load_turbine_parameters(path) == params


def test_default_file_from_source_tree(tmp_path, monkeypatch):
    # the finder as it sits in the source tree (src/vswt_common/vswt_common/config.py),
    # run from elsewhere
    from vswt_common import config as config_module
    source = CONFIG.resolve().parents[1] / 'src' / 'vswt_common' / 'vswt_common' / 'config.py'
    monkeypatch.setattr(config_module, '__file__', str(source))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert default_turbine_file() == CONFIG.resolve()


def test_default_file_from_install_prefix(tmp_path, monkeypatch, mapping):
    from vswt_common import config as config_module
    prefix = tmp_path / 'install'
    share = prefix / 'share' / 'vswt_common' / 'config'
    share.mkdir(parents=True)
    write_params(share, mapping)
    fake_module = tmp_path / 'lib' / 'python3' / 'site-packages' / 'vswt_common' / 'config.py'
    monkeypatch.setattr(config_module, '__file__', str(fake_module))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{tmp_path / "other"}:{prefix}')
    assert default_turbine_file() == share / 'turbine.yaml'


def test_default_file_missing_everywhere(tmp_path, monkeypatch):
    from vswt_common import config as config_module
    monkeypatch.setattr(config_module, 'config_dirs', lambda: [str(tmp_path / 'empty')])
    with pytest.raises(FileNotFoundError, match='not found'):
        default_turbine_file()

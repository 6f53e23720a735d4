"""One definition per parameter: declarations, validation and reading from the dataclass."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from vswt_common import schemas
from vswt_common.config import ConfigError, ParamsFile, load_params_file, validate_node_parameters
from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import check_fields, from_parameters, nested, param, schema_of
from vswt_controller import pi
from vswt_controller.qsmc import QsmcParameters
from vswt_controller.rbfnn import RbfSettings
from vswt_controller.smc import SmcParameters
from vswt_controller.swtc import SwtcParameters

TURBINE_YAML = Path(__file__).resolve().parents[2] / 'config' / 'turbine.yaml'


@dataclasses.dataclass(frozen=True)
class PiWithRateLimit(pi.PiParameters):
    """PiParameters plus one field: the whole edit that adds a parameter."""

    pitch_rate_limit: float = param(8.0, 'largest |d theta_ref/dt|', unit='deg/s',
                                    minimum=0.0)


def test_an_added_field_is_declared_validated_and_read(monkeypatch):
    monkeypatch.setattr(pi, 'PiParameters', PiWithRateLimit)
    assert 'pitch_rate_limit' in {p.name for p in schemas.schema_for('pi')}
    assert 'pitch_rate_limit' in schemas.all_parameter_names()
    sources = [load_params_file(TURBINE_YAML),
               ParamsFile('s.yaml', {'/**': {'region': 3},
                                     'pi': {'pitch_rate_limit': 5}})]
    setup = NodeSetup('pi', sources)          # what the node declares: setup.values
    assert setup.values['pitch_rate_limit'] == 5.0
    assert isinstance(setup.values['pitch_rate_limit'], float)
    settings = from_parameters(PiWithRateLimit, setup.values)
    assert settings.pitch_rate_limit == 5.0 and settings.kp == pi.KP_PAPER
    bad = ParamsFile('s.yaml', {'pi': {'pitch_rate_limit': -1.0}})
    with pytest.raises(ConfigError) as err:
        NodeSetup('pi', [sources[0], bad])
    assert str(err.value) == ("s.yaml [pi]: pitch_rate_limit = -1.0 is invalid: must be "
                              ">= 0 [deg/s]")


@dataclasses.dataclass(frozen=True)
class Checked:
    """A settings class whose every check comes from its fields' definitions."""

    gain: float = param(1.0, 'a gain', unit='1/s', minimum=0.0, exclusive_minimum=True)
    mode: str = param('a', 'a mode', choices=('a', 'b'))
    count: int = param(2, 'a count', minimum=1, maximum=5)
    poles: tuple = param([1.0, 2.0], 'two poles', length=2, name='filter.poles')
    plain: object = None                       # not a parameter: not checked

    def __post_init__(self):
        check_fields(self, 'checked')


def test_check_fields_converts_like_a_parameter_file():
    c = Checked(gain=2, poles=[3, 4], plain='anything')
    assert c.gain == 2.0 and isinstance(c.gain, float)
    assert c.poles == (3.0, 4.0)


@pytest.mark.parametrize('kwargs, message', [
    ({'gain': 0.0}, 'checked: gain = 0.0 is invalid: must be > 0 [1/s]'),
    ({'gain': float('nan')}, 'checked: gain = nan is invalid: must be finite (> 0 [1/s])'),
    ({'gain': True}, 'checked: gain = True is invalid: must be a number (> 0 [1/s])'),
    ({'mode': 'c'}, "checked: mode = 'c' is invalid: must be one of 'a', 'b'"),
    ({'count': 6}, 'checked: count = 6 is invalid: must be >= 1 and <= 5'),
    ({'count': 2.0}, 'checked: count = 2.0 is invalid: must be an integer (>= 1 and <= 5)'),
    ({'poles': (1.0,)}, 'checked: filter.poles = (1.0,) is invalid: must have 2 values, has 1'),
])
def test_check_fields_refuses_what_the_definition_refuses(kwargs, message):
    with pytest.raises(ConfigError) as err:
        Checked(**kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize('cls, where, kwargs, fragment', [
    (pi.PiParameters, 'pi', {'anti_windup': 'off'}, "anti_windup = 'off' is invalid"),
    (pi.PiParameters, 'pi', {'ki': float('inf')}, 'ki = inf is invalid: must be finite'),
    (SmcParameters, 'smc', {'lam': 0.0}, 'lambda = 0.0 is invalid: must be > 0 [1/s]'),
    (SmcParameters, 'smc', {'switching': 'tanh'}, "switching = 'tanh' is invalid"),
    (QsmcParameters, 'qsmc', {'lam_bar': -1.0}, 'lambda_bar = -1.0 is invalid'),
    (QsmcParameters, 'qsmc', {'boundary_layer': 0.0},
     'boundary_layer = 0.0 is invalid: must be > 0 [rad/s^4]'),
    (QsmcParameters, 'qsmc', {'reference_degree': 7}, 'reference.degree = 7 is invalid'),
    (RbfSettings, 'sliding-mode law', {'width': 0.0}, 'rbfnn.width = 0.0 is invalid'),
    (RbfSettings, 'sliding-mode law', {'initial_weights': ()}, 'rbfnn.initial_weights'),
    (SwtcParameters, 'swtc', {'efficiency': 1.5}, 'efficiency = 1.5 is invalid: must be > 0 '
     'and <= 1'),
    (SwtcParameters, 'swtc', {'optimal_gain': -2.0}, 'optimal_gain = -2.0 is invalid'),
])
def test_laws_built_in_python_are_checked_by_their_definitions(cls, where, kwargs, fragment):
    with pytest.raises(ValueError) as err:
        cls(**kwargs)
    assert str(err.value).startswith(f'{where}: ') and fragment in str(err.value)


def test_without_the_field_the_key_is_unknown():
    bad = ParamsFile('s.yaml', {'pi': {'pitch_rate_limit': 5.0}})
    with pytest.raises(ConfigError, match="unknown parameter 'pitch_rate_limit' for node 'pi'"):
        validate_node_parameters('pi', [bad], schemas.schema_for('pi'))


@pytest.mark.parametrize('node', schemas.CONTROLLERS + schemas.OBSERVERS)
def test_every_law_field_is_a_declared_parameter(node):
    cls = schemas.settings_class(node)
    declared = schema_of(cls)
    names = [p.name for p in declared]
    assert len(names) == len(set(names))
    own = [f for f in dataclasses.fields(cls) if f.metadata]
    assert len(declared) >= len(own) > 0
    for p in declared:                       # every default passes its own check
        assert p.check(p.default, 'default') == p.default
    # the defaults read back into the dataclass are its defaults
    assert from_parameters(cls, {p.name: p.default for p in declared}) == cls()


def test_nested_settings_are_dotted_and_lists_become_tuples():
    values = {'rbfnn.width': 2.0, 'rbfnn.initial_weights': [0.3], 'lambda': 60.0,
              'region': 2, 'turbine.rotor_radius': 63.0}
    s = from_parameters(SmcParameters, values)
    assert (s.rbf.width, s.rbf.initial_weights, s.lam) == (2.0, (0.3,), 60.0)
    assert s.rbf.layout == 'diagonal' and s.switching_gain == 15.0


def test_shared_fields_name_their_own_surface():
    smc = {p.name: p for p in schema_of(SmcParameters)}
    qsmc = {p.name: p for p in schema_of(QsmcParameters)}
    assert smc['boundary_layer'].units == 'rad/s^3' and qsmc['boundary_layer'].units == 'rad/s^4'
    assert 'sgn(S)' in smc['switching'].description
    assert 'sgn(S_bar)' in qsmc['switching'].description
    assert 'the 2 networks' in smc['rbfnn.authority'].description
    assert 'the 3 networks' in qsmc['rbfnn.authority'].description
    assert set(qsmc) - set(smc) == {'lambda_bar', 'rbfnn.eta_c', 'rbfnn.neurons_c'}


def test_kind_is_inferred_and_can_be_given():
    @dataclasses.dataclass(frozen=True)
    class Inner:
        on: bool = param(True, 'switch')

    @dataclasses.dataclass(frozen=True)
    class Example:
        count: int = param(3, 'how many', minimum=1)
        names: tuple = param(['a', 'b'], 'which', choices=('a', 'b', 'c'))
        gains: tuple = param((1, 2), 'gains', kind='float_list', length=2)
        inner: Inner = nested(Inner, 'inner')
        not_a_parameter: float = 0.0

    kinds = {p.name: (p.kind, p.default) for p in schema_of(Example)}
    assert kinds == {'count': ('int', 3), 'names': ('str_list', ['a', 'b']),
                     'gains': ('float_list', [1, 2]), 'inner.on': ('bool', True)}
    assert from_parameters(Example, {'inner.on': False}).inner.on is False


def test_names_of_every_node_are_known_without_importing_laws_for_common_keys():
    names = schemas.all_parameter_names()
    assert {'lambda', 'rbfnn.eta_c', 'region2.numerator', 'gamma_gain', 'horizon'} <= names
    assert 'no_such_parameter' not in names
    # a node checking its /** keys (common, infrastructure, turbine.*) imports no law
    code = ('import sys\n'
            'from vswt_common.config import load_params_file\n'
            'from vswt_common.lockstep import NodeSetup\n'
            f'files = [load_params_file(r"{TURBINE_YAML}"),\n'
            f'         load_params_file(r"{TURBINE_YAML.parent / "scenarios" / "region2.yaml"}")]\n'
            'NodeSetup("plant", files)\n'
            'print(sorted(m for m in sys.modules if m.startswith(("vswt_controller", '
            '"vswt_observers"))))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == '[]'


WIND_MEASUREMENT_YAML = TURBINE_YAML.parent / 'wind_measurement.yaml'


def _loader(node):
    if node == 'anemometer':
        from vswt_plant.anemometer import load_anemometer_parameters
        return load_anemometer_parameters
    from vswt_observers.wind_estimator import load_wind_estimator_parameters
    return load_wind_estimator_parameters


@pytest.mark.parametrize('node', sorted(schemas.WIND_MEASUREMENT_PARAMETERS))
def test_wind_measurement_fields_are_required_prefixed_parameters(node):
    cls = schemas.settings_class(node)
    declared = schema_of(cls)
    assert [p.name for p in declared] == [f'{node}.{f.name}' for f in dataclasses.fields(cls)]
    assert all(p.default is None for p in declared)    # the file is their one source
    assert {p.name for p in schemas.schema_for(node)} >= {p.name for p in declared}
    # what the node reads of its validated values is what the models' loader reads
    setup = NodeSetup(node, [load_params_file(TURBINE_YAML),
                             load_params_file(WIND_MEASUREMENT_YAML)])
    assert from_parameters(cls, setup.values) == _loader(node)()


@pytest.mark.parametrize('node, key, value, says', [
    ('anemometer', 'noise_std', -0.1, 'must be >= 0 [m/s]'),
    ('anemometer', 'induction_from', 'lidar',
     "must be one of 'power_coefficient', 'thrust_coefficient'"),
    ('anemometer', 'seed', 1.5, 'must be an integer (>= 0)'),
    ('wind_estimator', 'measurement_noise', 0.0, 'must be > 0 [(rad/s)^2]'),
    ('wind_estimator', 'initial_variances', [1.0, 2.0], 'must have 3 values, has 2'),
])
def test_a_bad_wind_measurement_value_is_one_line_as_for_a_law(tmp_path, node, key, value,
                                                              says):
    data = yaml.safe_load(WIND_MEASUREMENT_YAML.read_text(encoding='utf-8'))
    data[node]['ros__parameters'][node][key] = value
    bad = tmp_path / 'wind_measurement.yaml'
    bad.write_text(yaml.safe_dump(data), encoding='utf-8')
    expected = f'{bad} [{node}]: {node}.{key} = {value!r} is invalid: {says}'
    with pytest.raises(ConfigError) as err:        # the node's (and the launcher's) check
        NodeSetup(node, [load_params_file(TURBINE_YAML), load_params_file(bad)])
    assert str(err.value) == expected
    with pytest.raises(ConfigError) as err:        # the models' loader says the same
        _loader(node)(bad)
    assert str(err.value) == expected

"""Property-based tests: the config loader and the model never fail in unexpected ways."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vswt_common import schemas
from vswt_common.config import (
    ConfigError,
    ParamsFile,
    find_config,
    load_params_file,
    params_from_data,
    validate_node_parameters,
)
from vswt_common.turbine import load_turbine_parameters
from vswt_plant.friction import FrictionParameters
from vswt_plant.model import TurbineModel, Uncertainty

TURBINE = load_turbine_parameters()
WIND_MEASUREMENT = load_params_file(find_config('wind_measurement.yaml'))
MODEL = TurbineModel(TURBINE)

yaml_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                         st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
yaml_values = st.one_of(yaml_scalars, st.lists(yaml_scalars, max_size=10))


@pytest.mark.slow
@pytest.mark.parametrize('node', sorted(schemas.NODE_SCHEMAS))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_any_value_is_accepted_or_a_config_error(node, data):
    """Whatever value a file gives a declared parameter: accepted, or ConfigError naming it."""
    param = data.draw(st.sampled_from(schemas.schema_for(node)))
    value = data.draw(yaml_values)
    # parameters with no default: the wind-measurement nodes' come from their one file
    # (config/wind_measurement.yaml), the others (paths) are any string
    given = WIND_MEASUREMENT.sections.get(node, {})
    required = {p.name: given.get(p.name, 'x') for p in schemas.schema_for(node)
                if p.default is None}
    source = ParamsFile('f.yaml', {node: {**required, param.name: value}})
    try:
        values = validate_node_parameters(node, [source], schemas.schema_for(node),
                                          known_elsewhere=schemas.all_parameter_names(),
                                          prefixes_elsewhere=('turbine.',))
    except ConfigError as exc:
        text = str(exc)
        assert param.name in text and 'f.yaml' in text and '\n' not in text
        return
    checked = values[param.name]
    if param.kind == 'float':
        assert isinstance(checked, float) and math.isfinite(checked)
    if param.minimum is not None and param.kind in ('float', 'int'):
        assert checked >= param.minimum


@settings(max_examples=60, deadline=None)
@given(name=st.text(alphabet='abcdefghijklmnopqrstuvwxyz_.', min_size=1, max_size=20))
def test_unknown_keys_are_rejected(name):
    known = {p.name for p in schemas.schema_for('plant')}
    source = params_from_data({'plant': {'ros__parameters': {name: 1.0}}}, 'f.yaml')
    flat = next(iter(source.sections['plant']))
    if flat in known:
        return
    with pytest.raises(ConfigError, match='unknown parameter'):
        validate_node_parameters('plant', [source], schemas.schema_for('plant'))


state_in_envelope = st.tuples(
    st.floats(0.0, 3.0),            # rotor speed [rad/s] (0 included: the aero guard)
    st.floats(0.0, 300.0),          # generator speed [rad/s]
    st.floats(-0.1, 0.1),           # shaft twist [rad]
    st.floats(-2.0, 2.0),           # tower displacement [m]
    st.floats(-2.0, 2.0),           # tower velocity [m/s]
    st.floats(0.0, 25.0),           # pitch [deg]
    st.floats(-20.0, 20.0),         # pitch rate [deg/s]
    st.floats(-7.2e4, 7.2e4),       # generator torque [N m]
)


@settings(max_examples=300, deadline=None)
@given(x=state_in_envelope, wind=st.floats(0.0, 30.0), t=st.floats(0.0, 1e4),
       pitch_ref=st.floats(0.0, 25.0), torque_ref=st.floats(-7.12656e4, 7.12656e4),
       uncertain=st.booleans())
def test_model_is_finite_inside_the_envelope(x, wind, t, pitch_ref, torque_ref, uncertain):
    unc = Uncertainty(friction=FrictionParameters()) if uncertain else None
    x = np.array(x)
    dx = MODEL.derivatives(t, x, np.array([pitch_ref, torque_ref]), wind, unc)
    assert dx.shape == (8,) and np.all(np.isfinite(dx))
    if wind - x[4] > 0.5:
        # lambda and C_p are defined for a positive relative wind (eq. 4); at or below zero
        # relative wind lambda is infinite by definition (documented in aero.py)
        out = MODEL.outputs(x, wind, unc)
        assert all(np.isfinite(v) for v in out.values()), out

"""Shared fixtures of the ROS-free unit tests.

The turbine of config/turbine.yaml; the .msg tree and type store of the bag tests.
"""

import pytest

from vswt_common.turbine import load_turbine_parameters
from vswt_plant.model import TurbineModel


@pytest.fixture(scope='module')
def params():
    """Return the paper's turbine (Table A1 and the actuator limits), from config/turbine.yaml."""
    return load_turbine_parameters()


@pytest.fixture(scope='module')
def turbine(params):
    """Return the same turbine, under the name the bag-analysis tests use."""
    return params


@pytest.fixture(scope='module')
def model(params):
    """Return the eq. (22) model of the paper's turbine."""
    return TurbineModel(params)


@pytest.fixture
def prefix(tmp_path):
    """Return a ``share/<pkg>/msg`` tree of the bag tests' .msg texts (bag_helpers)."""
    from bag_helpers import make_prefix
    return make_prefix(tmp_path / 'prefix')


@pytest.fixture
def typestore():
    """Return a rosbags type store of the bag tests' .msg texts (bag_helpers)."""
    from bag_helpers import make_typestore
    return make_typestore()

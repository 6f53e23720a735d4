"""Shared fixtures of the ROS-free unit tests: the turbine of config/turbine.yaml."""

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

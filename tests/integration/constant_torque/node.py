"""The constant-torque controller node and its console script's ``main``."""

from vswt_common.runner import run_standalone
from vswt_controller.controller_node import ControllerNode

from . import NAME
from .law import ConstantTorqueStep


class ConstantTorqueNode(ControllerNode):
    """Publishes the constant torque of :class:`.law.ConstantTorqueStep` every step."""

    step_class = ConstantTorqueStep

    def __init__(self, setup, name: str = NAME):
        super().__init__(setup, name)


def main(argv=None):
    """Run the node (its console script, ``vswt-constant_torque``)."""
    raise SystemExit(run_standalone(f'vswt-{NAME}', NAME, ConstantTorqueNode, argv))

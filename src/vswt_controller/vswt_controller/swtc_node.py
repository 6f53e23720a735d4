"""SWTC node: the standard wind turbine controller of eq. (84), Region II.

Reads only the measured rotor speed; pitch stays at 0 deg (torque control region).
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import SwtcStep


class SwtcNode(ControllerNode):
    """T_g,ref = (K_opt omega_r^2 - D_t omega_r) / eta_g, eq. (84), on the generator side."""

    step_class = SwtcStep

    def __init__(self, setup: NodeSetup, name: str = 'swtc'):
        super().__init__(setup, name)
        self.law = self.core.law



def main(argv=None):
    """Run the SWTC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-swtc', 'swtc', SwtcNode, argv))


if __name__ == '__main__':
    main()

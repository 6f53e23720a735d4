"""SMC node: the sliding mode controller of eq. (63), and the node base of both sliding laws.

Same inputs as the QSMC node (``/rotor_speed``, ``/wind``, ``/state_estimate``,
``/disturbance_estimate``; never ``/truth/*``) and the same region handling; the command
is u_c of eq. (63) itself (no integrator). Region III gains come from a parameter file
(``config/variants/<variant>/smc_region3.yaml``).

:class:`SlidingNode` is the node body QSMC (:mod:`.qsmc_node`) and SMC share, beside
:class:`.smc.SlidingBase`, the law base they share.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import SmcStep


class SlidingNode(ControllerNode):
    """Shared node body of QSMC and SMC: messages in, law step, command out."""

    def __init__(self, setup: NodeSetup, name: str):
        super().__init__(setup, name)
        self.law = self.core.law
        self.get_logger().info(self.core.describe())


class SmcNode(SlidingNode):
    """u_c of eq. (63) on the estimates of SMO and NFDO."""

    step_class = SmcStep

    def __init__(self, setup: NodeSetup, name: str = 'smc'):
        super().__init__(setup, name)



def main(argv=None):
    """Run the SMC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-smc', 'smc', SmcNode, argv))


if __name__ == '__main__':
    main()

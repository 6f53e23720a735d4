"""SMC node: the sliding mode controller of eq. (63).

Same inputs as the QSMC node (``/rotor_speed``, ``/wind``, ``/state_estimate``,
``/disturbance_estimate``; never ``/truth/*``) and the same region handling; the command
is u_c of eq. (63) itself (no integrator). Region III gains come from a parameter file
(``config/variants/<variant>/smc_region3.yaml``).
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .qsmc_node import SlidingNode
from .smc import SmcController, SmcParameters


class SmcNode(SlidingNode):
    """u_c of eq. (63) on the estimates of SMO and NFDO."""

    law_class = SmcController
    settings_class = SmcParameters

    def __init__(self, setup: NodeSetup, name: str = 'smc'):
        super().__init__(setup, name)


def main(argv=None):
    """Run the SMC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-smc', 'smc', SmcNode, argv))


if __name__ == '__main__':
    main()

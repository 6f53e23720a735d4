"""Full-range controller nodes: a Region II law below rated, a Region III law above.

``swtc_pi`` (SWTC eq. 84 + PI eq. 85), ``qft_full`` (QFT eqs 86a/86b), ``smc_full`` (SMC
eq. 63) and ``qsmc_full`` (QSMC eq. 68), each switched on the filtered control-side wind
with hysteresis and handed over without a bump (:mod:`.full_range`,
:mod:`.region_switch`). Inputs as the sub-laws need them plus ``/wind`` (the switch);
never ``/truth/*``. The sliding pairs run with the SMO and the NFDO.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import QftFullStep, QsmcFullStep, SmcFullStep, SwtcPiStep


class FullRangeNode(ControllerNode):
    """Shared node body: messages in, the full-range step, command out."""

    def __init__(self, setup: NodeSetup, name: str):
        super().__init__(setup, name)
        s = self.core.switch
        self.get_logger().info(f'{name}: Region III above {s.up:g} m/s, Region II below '
                               f'{s.down:g} m/s of the filtered wind')
        describe = getattr(self.core, 'describe', None)
        if describe is not None:                   # the sliding pairs: each law's gains
            self.get_logger().info(describe())


class SwtcPiNode(FullRangeNode):
    """SWTC (84) below rated, PI (85) above."""

    step_class = SwtcPiStep

    def __init__(self, setup: NodeSetup, name: str = 'swtc_pi'):
        super().__init__(setup, name)


class QftFullNode(FullRangeNode):
    """QFT (86a) below rated, (86b) above."""

    step_class = QftFullStep

    def __init__(self, setup: NodeSetup, name: str = 'qft_full'):
        super().__init__(setup, name)


class SmcFullNode(FullRangeNode):
    """SMC (63) of each region, on the estimates of SMO and NFDO."""

    step_class = SmcFullStep

    def __init__(self, setup: NodeSetup, name: str = 'smc_full'):
        super().__init__(setup, name)


class QsmcFullNode(FullRangeNode):
    """QSMC (68) of each region, on the estimates of SMO and NFDO."""

    step_class = QsmcFullStep

    def __init__(self, setup: NodeSetup, name: str = 'qsmc_full'):
        super().__init__(setup, name)


def main_swtc_pi(argv=None):
    """Run the swtc_pi controller node (console script)."""
    raise SystemExit(run_standalone('vswt-swtc_pi', 'swtc_pi', SwtcPiNode, argv))


def main_qft_full(argv=None):
    """Run the qft_full controller node (console script)."""
    raise SystemExit(run_standalone('vswt-qft_full', 'qft_full', QftFullNode, argv))


def main_smc_full(argv=None):
    """Run the smc_full controller node (console script)."""
    raise SystemExit(run_standalone('vswt-smc_full', 'smc_full', SmcFullNode, argv))


def main_qsmc_full(argv=None):
    """Run the qsmc_full controller node (console script)."""
    raise SystemExit(run_standalone('vswt-qsmc_full', 'qsmc_full', QsmcFullNode, argv))

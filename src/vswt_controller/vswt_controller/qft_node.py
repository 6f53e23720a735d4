"""QFT node: the comparators of eqs (86a) (Region II) and (86b) (Region III).

Reads the measured rotor speed and the wind (Region II tracks omega_r,opt = lambda_opt
v_w / R of eq. 24). The transfer function of the scenario's ``region`` is realised and
discretised at the control period with scipy.signal (:mod:`vswt_controller.qft`).
Region II: T_g,ref = G_86a e, theta_ref = 0; Region III: theta_ref = G_86b e,
T_g,ref = 40680.17 N m. Commands are clipped to the actuator limits, the filter's
integrator is clamped there.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import QftStep


class QftNode(ControllerNode):
    """Eq. (86a) or (86b) as a discrete LTI filter of the rotor-speed error."""

    step_class = QftStep

    def __init__(self, setup: NodeSetup, name: str = 'qft'):
        super().__init__(setup, name)
        self.law = self.core.law



def main(argv=None):
    """Run the QFT controller node (console script)."""
    raise SystemExit(run_standalone('vswt-qft', 'qft', QftNode, argv))


if __name__ == '__main__':
    main()

"""SWTC node: the standard wind turbine controller of eq. (84), Region II.

Reads only the measured rotor speed; pitch stays at 0 deg (torque control region).
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .swtc import SwtcParameters, swtc_torque


class SwtcNode(ControllerNode):
    """T_g,ref = (K_opt omega_r^2 - D_t omega_r) / eta_g, eq. (84), on the generator side."""

    inputs = ('rotor_speed',)

    def __init__(self, setup: NodeSetup, name: str = 'swtc'):
        super().__init__(setup, name)
        self.law = from_parameters(SwtcParameters, self.params)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return 0.0, swtc_torque(inputs['rotor_speed'].rotor_speed, self.turbine, self.law)


def main(argv=None):
    """Run the SWTC controller node (console script)."""
    raise SystemExit(run_standalone('vswt-swtc', 'swtc', SwtcNode, argv))


if __name__ == '__main__':
    main()

"""PI node: the Region III pitch comparator of eq. (85).

Reads only the measured rotor speed. theta_ref = K_p e1 + K_i int e1 (clipped to the
pitch limits, integral clamped there), T_g,ref held at the rated generator torque
P_e,nom / omega_g,nom = 40680.17 N m. The law is in :mod:`vswt_controller.pi`; its
parameters (``kp``, ``ki``, ``error``, ``error_side``, ``output_units``,
``anti_windup``, ``initial_integral``) are the fields of
:class:`~vswt_controller.pi.PiParameters`.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import PiStep


class PiNode(ControllerNode):
    """theta_ref of eq. (85) from /rotor_speed; T_g,ref = rated. Region III only."""

    step_class = PiStep

    def __init__(self, setup: NodeSetup, name: str = 'pi'):
        super().__init__(setup, name)
        self.law = self.core.law



def main(argv=None):
    """Run the PI controller node (console script)."""
    raise SystemExit(run_standalone('vswt-pi', 'pi', PiNode, argv))


if __name__ == '__main__':
    main()

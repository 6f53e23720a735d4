"""PI node: the Region III pitch comparator of eq. (85).

Reads only the measured rotor speed. theta_ref = K_p e1 + K_i int e1 (clipped to the
pitch limits, integral clamped there), T_g,ref held at the rated generator torque
P_e,nom / omega_g,nom = 40680.17 N m. The law is in :mod:`vswt_controller.pi`; its
parameters (``kp``, ``ki``, ``error``, ``error_side``, ``output_units``,
``anti_windup``, ``initial_integral``) are the fields of
:class:`~vswt_controller.pi.PiParameters`.
"""

from vswt_common.config import ConfigError
from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .pi import PiController, PiParameters


class PiNode(ControllerNode):
    """theta_ref of eq. (85) from /rotor_speed; T_g,ref = rated. Region III only."""

    inputs = ('rotor_speed',)

    def __init__(self, setup: NodeSetup, name: str = 'pi'):
        if setup.values['region'] != 3:
            raise ConfigError(f'node {name!r}: the PI law (85) is the Region III pitch '
                              f'comparator; set region: 3 (got region: '
                              f'{setup.values["region"]})')
        super().__init__(setup, name)
        law = from_parameters(PiParameters, self.params)
        self.law = PiController(self.turbine, self.period_s, law)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.law.step(inputs['rotor_speed'].rotor_speed)


def main(argv=None):
    """Run the PI controller node (console script)."""
    raise SystemExit(run_standalone('vswt-pi', 'pi', PiNode, argv))


if __name__ == '__main__':
    main()

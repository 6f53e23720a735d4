"""Open-loop node: publishes the sinusoidal inputs of the paper's SMO test every step.

It reads ``/rotor_speed`` only to stay in lockstep (the command of step k is published
once the plant has reached step k); the command does not depend on it.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .openloop import OpenLoopParameters


class OpenLoopNode(ControllerNode):
    """u1 = pitch(t), u2 = torque(t): sinusoids, independent of the measurement."""

    inputs = ('rotor_speed',)

    def __init__(self, setup: NodeSetup, name: str = 'openloop'):
        super().__init__(setup, name)
        settings = from_parameters(OpenLoopParameters, self.params)
        self.pitch = settings.pitch
        self.torque = settings.torque

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.pitch(time_s), self.torque(time_s)


def main(argv=None):
    """Run the open-loop controller node (console script)."""
    raise SystemExit(run_standalone('vswt-openloop', 'openloop', OpenLoopNode, argv))


if __name__ == '__main__':
    main()

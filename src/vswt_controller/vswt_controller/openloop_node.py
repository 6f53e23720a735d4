"""Open-loop node: publishes the sinusoidal inputs of the paper's SMO test every step.

It reads ``/rotor_speed`` only to stay in lockstep (the command of step k is published
once the plant has reached step k); the command does not depend on it.
"""

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import OpenLoopStep


class OpenLoopNode(ControllerNode):
    """u1 = pitch(t), u2 = torque(t): sinusoids, independent of the measurement."""

    step_class = OpenLoopStep

    def __init__(self, setup: NodeSetup, name: str = 'openloop'):
        super().__init__(setup, name)



def main(argv=None):
    """Run the open-loop controller node (console script)."""
    raise SystemExit(run_standalone('vswt-openloop', 'openloop', OpenLoopNode, argv))


if __name__ == '__main__':
    main()

r"""A controller made for the fault tests: it speaks the lockstep protocol, breaks the rules.

It takes the place of the ``swtc`` node (same node name, same parameters) and answers each
``/rotor_speed`` of step ``k`` with a ``/command`` stamped ``t_k`` and a ``STEP_DONE``,
through :class:`vswt_common.lockstep.LockstepMixin` like every vswt node. Its command is
pitch 0 deg and a generator torque of 0 N m before step ``--from-step``, and
``--torque`` (any float text Python reads, ``nan`` and ``1e6`` included) from that step
on, sent unsaturated. It ends with the run (``/vswt/run_end``).

Run::

    python rogue_controller.py --torque nan --from-step 5 \
        --ros-args --params-file config/turbine.yaml --params-file <scenario>
"""

import argparse
import sys

from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import LockstepMixin, NodeSetup, sim_time_overrides, stamp_to_ns
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, RotorSpeed

#: The node name the launcher's graph expects of the controller it stands in for.
NODE_NAME = 'swtc'

#: What its Command messages name as their controller (the plant quotes it in a fault).
CONTROLLER = 'rogue'


class RogueController(LockstepMixin, Node):
    """One unsaturated command per step: 0 N m, then ``torque`` from ``from_step`` on.

    Parameters
    ----------
    setup : NodeSetup
        Validated parameters of the node it stands in for.
    torque : float
        Generator torque reference [N m] sent from ``from_step`` on.
    from_step : int
        First step whose command carries ``torque``.
    """

    def __init__(self, setup: NodeSetup, torque: float, from_step: int):
        Node.__init__(self, NODE_NAME, **sim_time_overrides())
        self.init_lockstep(setup)
        self.torque = torque
        self.from_step = from_step
        self._pub = self.step_publisher(Command, topics.COMMAND)
        self.step_subscription(RotorSpeed, topics.ROTOR_SPEED, self._on_speed)

    def _on_speed(self, msg: RotorSpeed) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        cmd = Command()
        cmd.header.stamp = msg.header.stamp
        cmd.controller = CONTROLLER
        cmd.pitch_ref_deg = 0.0
        cmd.generator_torque_ref = (self.torque if self.step_index(stamp_ns) >= self.from_step
                                    else 0.0)
        self.publish_counted(self._pub, cmd)
        self.step_done(stamp_ns)


def main(argv=None) -> int:
    """Parse ``--torque`` and ``--from-step``, then run the node until the run ends.

    Parameters
    ----------
    argv : list of str, optional
        Command line (default: ``sys.argv``); ROS arguments follow ``--ros-args``.

    Returns
    -------
    int
        Exit code of :func:`vswt_common.runner.run_standalone`.
    """
    argv = list(sys.argv if argv is None else argv)
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(prog='rogue_controller')
    parser.add_argument('--torque', type=float, required=True)
    parser.add_argument('--from-step', type=int, default=0)
    args = parser.parse_args(own)
    return run_standalone('rogue_controller', NODE_NAME,
                          lambda setup: RogueController(setup, args.torque, args.from_step),
                          argv)


if __name__ == '__main__':
    raise SystemExit(main())

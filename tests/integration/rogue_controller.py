r"""A controller made for the fault tests: a plain rclpy node that breaks the rules.

It follows the lockstep contract of docs/writing-a-controller.md and nothing more (no
vswt_common): it takes the place of the ``swtc`` node (same node name) and answers each
``/rotor_speed`` stamped ``t_k`` with one ``/command`` stamped ``t_k``, with rclpy's default
QoS (reliable, volatile, depth 10). Its command is pitch 0 deg and a generator torque of
0 N m before step ``--from-step``, and ``--torque`` (any float text Python reads, ``nan``
and ``1e6`` included) from that step on, sent unsaturated. It ends with the run
(``/vswt/run_end``, exit code 0).

Run::

    python rogue_controller.py --torque nan --from-step 5 \
        --ros-args --params-file config/turbine.yaml --params-file <scenario>
"""

import argparse
import signal
import sys

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from vswt_interfaces.msg import Command, RotorSpeed, StepAck

#: The node name the launcher's graph expects of the controller it stands in for.
NODE_NAME = 'swtc'

#: What its Command messages name as their controller (the plant quotes it in a fault).
CONTROLLER = 'rogue'

#: Control period of the scenarios it runs in [ns] (config/scenarios/region2.yaml).
PERIOD_NS = 10_000_000


class RogueController(Node):
    """One unsaturated command per step: 0 N m, then ``torque`` from ``from_step`` on.

    Parameters
    ----------
    torque : float
        Generator torque reference [N m] sent from ``from_step`` on.
    from_step : int
        First step whose command carries ``torque``.
    """

    def __init__(self, torque: float, from_step: int):
        super().__init__(NODE_NAME)
        self.torque = torque
        self.from_step = from_step
        self.finished = False
        self._pub = self.create_publisher(Command, '/command', 10)
        self.create_subscription(RotorSpeed, '/rotor_speed', self._on_speed, 10)
        self.create_subscription(StepAck, '/vswt/run_end', self._on_end, 10)

    def _on_speed(self, msg: RotorSpeed) -> None:
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        cmd = Command()
        cmd.header.stamp = msg.header.stamp
        cmd.controller = CONTROLLER
        cmd.pitch_ref_deg = 0.0
        cmd.generator_torque_ref = (self.torque if stamp_ns // PERIOD_NS >= self.from_step
                                    else 0.0)
        self._pub.publish(cmd)

    def _on_end(self, msg: StepAck) -> None:
        self.finished = True


def main(argv=None) -> int:
    """Parse ``--torque`` and ``--from-step``, then spin the node until the run ends.

    Parameters
    ----------
    argv : list of str, optional
        Command line (default: ``sys.argv``); ROS arguments follow ``--ros-args``.

    Returns
    -------
    int
        0 when the run ended, 130 on a stop signal.
    """
    argv = list(sys.argv if argv is None else argv)
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(prog='rogue_controller')
    parser.add_argument('--torque', type=float, required=True)
    parser.add_argument('--from-step', type=int, default=0)
    args = parser.parse_args(own)
    stopped = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stopped.append(signum))
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = RogueController(args.torque, args.from_step)
    try:
        while rclpy.ok() and not node.finished and not stopped:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 130 if stopped and not node.finished else 0


if __name__ == '__main__':
    raise SystemExit(main())

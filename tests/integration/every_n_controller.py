"""A plain rclpy controller with one more output, published every N steps (``/topic@N``).

For each ``/rotor_speed`` stamped t_k it publishes one ``/command`` stamped t_k (pitch 0,
torque 0: a short Region II run stays far from any limit) and, at the steps ``k % N ==
0``, a ``vswt_interfaces/Wind`` stamped t_k on ``--topic``: what a scenario declares as
``vswt.external_publishes: [/command, "<topic>@N"]``. It ends with the run.

Run::

    python every_n_controller.py --topic /mine/estimate --every 3 --ros-args ...
"""

import argparse
import sys

import rclpy
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from vswt_interfaces.msg import Command, RotorSpeed, StepAck, Wind

#: Control period of the scenario it runs in [ns] (config/scenarios/region2.yaml).
PERIOD_NS = 10_000_000


class EveryNController(Node):
    """``/command`` every step, ``topic`` every ``every`` steps."""

    def __init__(self, topic: str, every: int):
        super().__init__('every_n')
        self.every = every
        self.finished = False
        self._cmd = self.create_publisher(Command, '/command', 10)
        self._extra = self.create_publisher(Wind, topic, 10)
        self.create_subscription(RotorSpeed, '/rotor_speed', self._on_speed, 10)
        self.create_subscription(StepAck, '/vswt/run_end', self._on_end, 10)

    def _on_speed(self, msg: RotorSpeed) -> None:
        step = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // PERIOD_NS
        cmd = Command()
        cmd.header.stamp = msg.header.stamp
        cmd.controller = self.get_name()
        self._cmd.publish(cmd)
        if step % self.every == 0:
            extra = Wind()
            extra.header.stamp = msg.header.stamp
            extra.wind_speed = float(step)
            self._extra.publish(extra)

    def _on_end(self, msg: StepAck) -> None:
        self.finished = True


def main() -> int:
    """Spin until the run ends."""
    argv = remove_ros_args(sys.argv)
    parser = argparse.ArgumentParser()
    parser.add_argument('--topic', required=True)
    parser.add_argument('--every', type=int, required=True)
    args = parser.parse_args(argv[1:])
    rclpy.init(args=sys.argv)
    node = EveryNController(args.topic, args.every)
    try:
        while rclpy.ok() and not node.finished:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

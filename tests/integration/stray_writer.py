"""A stray writer for the single-writer tests: a plain rclpy node that publishes a loop topic.

It makes a publisher of ``--topic`` (``/rotor_speed`` or ``/command``) under the node name
``--name`` with rclpy's default QoS and publishes one message stamped ``t = 0`` a second
(a stale stamp: the lockstep inputs drop it, the graph still shows the writer). It ends on
``/vswt/run_end``, SIGINT or SIGTERM (exit code 0).

Run::

    python stray_writer.py --topic /rotor_speed --name plant_stray
"""

import argparse
import signal

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from vswt_interfaces.msg import Command, RotorSpeed, StepAck

TYPES = {'/rotor_speed': RotorSpeed, '/command': Command}


def main():
    """Publish until the run ends or a stop signal comes."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--topic', choices=sorted(TYPES), required=True)
    parser.add_argument('--name', required=True)
    args, ros_args = parser.parse_known_args()
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(args.name)
    pub = node.create_publisher(TYPES[args.topic], args.topic, 10)
    node.create_subscription(StepAck, '/vswt/run_end', lambda msg: stop.append(0), 10)
    node.create_timer(1.0, lambda: pub.publish(TYPES[args.topic]()))
    print(f'{args.name}: publishing {args.topic}', flush=True)
    while not stop and rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()

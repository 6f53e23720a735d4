"""The SWTC law of eq. (84) as a plain ROS 2 node: a complete vswt controller.

T_g,ref = (K_opt w^2 - D_t w) / eta_g / N_g with K_opt = 0.5 pi rho R^5 C_p,max / lambda_opt^3
(generator side), pitch 0 deg: Region II. Nothing of vswt is imported; the contract
(docs/writing-a-controller.md) is: for each /rotor_speed stamped t_k, one /command stamped
t_k. Run it in place of vswt's own SWTC:

    vswt run --controller-cmd "python examples/swtc_controller.py"
"""
import math

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from vswt_interfaces.msg import Command, RotorSpeed, StepAck

TURBINE = ('air_density', 'rotor_radius', 'max_power_coefficient', 'optimal_tip_speed_ratio',
           'gear_ratio', 'max_generator_torque')


class SwtcController(Node):
    """Answers every measured rotor speed with the torque of eq. (84)."""

    def __init__(self):
        super().__init__('swtc_example')
        t = {k: self.declare_parameter(f'turbine.{k}', rclpy.Parameter.Type.DOUBLE).value
             for k in TURBINE}                  # from config/turbine.yaml (--params-file)
        self.efficiency = self.declare_parameter('efficiency', 1.0).value       # eta_g
        self.damping = self.declare_parameter('drivetrain_damping', 0.0).value  # D_t
        self.k_opt = (0.5 * math.pi * t['air_density'] * t['rotor_radius'] ** 5
                      * t['max_power_coefficient'] / t['optimal_tip_speed_ratio'] ** 3)
        self.gear_ratio = t['gear_ratio']
        self.max_torque = t['max_generator_torque']
        self.finished = False
        self.pub = self.create_publisher(Command, '/command', 10)
        self.create_subscription(RotorSpeed, '/rotor_speed', self.on_rotor_speed, 10)
        self.create_subscription(StepAck, '/vswt/run_end', self.on_run_end, 10)

    def on_rotor_speed(self, msg):
        """Publish the command of the measurement's step, stamped like it."""
        w = msg.rotor_speed                                          # omega_r [rad/s]
        torque = (self.k_opt * w * w - self.damping * w) / self.efficiency / self.gear_ratio
        cmd = Command()
        cmd.header.stamp = msg.header.stamp                          # t_k in, t_k out
        cmd.controller = self.get_name()
        cmd.pitch_ref_deg = 0.0
        cmd.generator_torque_ref = min(max(torque, -self.max_torque), self.max_torque)
        self.pub.publish(cmd)

    def on_run_end(self, msg):
        """Stop spinning: the clock ended the run."""
        self.finished = True


def main():
    """Spin the controller until the run ends."""
    rclpy.init()
    node = SwtcController()
    try:
        while rclpy.ok() and not node.finished:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()

"""Plant node: the 8-state nonlinear turbine of eq. (22), stepped in lockstep.

Step ``k`` of the plant has two halves:

1. on ``/wind`` stamped ``t_k``: publish the measurement ``/rotor_speed`` (y = x1, the only
   thing the control side ever sees) and the ground truth ``/truth/plant_state``;
2. on ``/command`` stamped ``t_k``: saturate it to the actuator limits and integrate
   x(t_k) -> x(t_k + T) with fixed-step RK4, command and wind held over the period
   (zero-order hold); then acknowledge the step.

A state that is not finite stops the run with a fault naming the step.
"""

import math

import numpy as np
from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import LockstepMixin, NodeSetup, StampedInputs, ns_to_stamp, \
    run_standalone, sim_time_overrides, stamp_to_ns
from vswt_interfaces.msg import Command, PlantState, RotorSpeed, Wind

from .friction import FrictionParameters
from .integrate import PlantSimulator
from .model import TurbineModel, Uncertainty, saturate_command


def uncertainty_from_setup(setup: NodeSetup):
    """Friction (19) and d(t) from the node parameters, or None when uncertainty is off."""
    v = setup.values
    if not v['uncertainty']:
        return None
    friction = FrictionParameters(coulomb=v['friction.coulomb'], stiction=v['friction.stiction'],
                                  viscous=v['friction.viscous'],
                                  stiction_velocity=v['friction.stiction_velocity'])
    return Uncertainty(friction=friction, disturbance_amplitude=v['disturbance.amplitude'],
                       disturbance_frequency=v['disturbance.frequency'],
                       disturbance_gains=np.asarray(v['disturbance.gains'], dtype=float))


class PlantNode(LockstepMixin, Node):
    """Publishes ``/rotor_speed`` and ``/truth/plant_state``; consumes ``/wind``, ``/command``."""

    def __init__(self, setup: NodeSetup, name: str = 'plant'):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.model = TurbineModel(self.turbine)
        self.uncertainty = uncertainty_from_setup(setup)
        self.sim = PlantSimulator(self.model, np.asarray(self.params['initial_state'], float),
                                  uncertainty=self.uncertainty, substeps=self.params['substeps'])
        self.period_s = self.period_ns * 1e-9
        self._inputs = StampedInputs(('wind', 'command'))
        self._next_ns = 0            # stamp of the step the plant is at
        self._measured = False       # measurement of _next_ns published, waiting for command
        self._wind_speed = float('nan')
        self._applied = np.zeros(2)  # command held over the period that ends at _next_ns
        self._saturated = False
        self._speed_pub = self.step_publisher(RotorSpeed, topics.ROTOR_SPEED)
        self._truth_pub = self.step_publisher(PlantState, topics.PLANT_STATE)
        self._speed_msg = RotorSpeed()
        self._truth_msg = PlantState()
        self.step_subscription(Wind, topics.WIND, self._on_wind)
        self.step_subscription(Command, topics.COMMAND, self._on_command)

    # -- callbacks ----------------------------------------------------------------------
    def _on_wind(self, msg: Wind) -> None:
        self._inputs.put('wind', stamp_to_ns(msg.header.stamp), msg)
        self._advance_pipeline()

    def _on_command(self, msg: Command) -> None:
        self._inputs.put('command', stamp_to_ns(msg.header.stamp), msg)
        self._advance_pipeline()

    def _advance_pipeline(self) -> None:
        while True:
            stamp = self._next_ns
            if not self._measured:
                got = self._inputs.take(stamp, ('wind',))
                if got is None:
                    return
                self._wind_speed = float(got['wind'].wind_speed)
                self._publish_measurement(stamp)
                self._measured = True
            got = self._inputs.take(stamp, ('command',))
            if got is None:
                return
            cmd = got['command']
            u, saturated = saturate_command(
                np.array([cmd.pitch_ref_deg, cmd.generator_torque_ref], dtype=float), self.turbine)
            self._applied = u
            self._saturated = bool(saturated)
            self.sim.advance(u, self._wind_speed, self.period_s)
            self._measured = False
            self._next_ns = stamp + self.period_ns
            if not np.all(np.isfinite(self.sim.state)):
                self.fault(stamp, f'plant: state is not finite after step {stamp // self.period_ns}'
                                  f' (t = {stamp * 1e-9:.3f} s): {self.sim.state.tolist()}')
                return
            self.step_done(stamp)

    # -- outputs ------------------------------------------------------------------------
    def _publish_measurement(self, stamp_ns: int) -> None:
        x = self.sim.state
        speed = self._speed_msg
        ns_to_stamp(stamp_ns, speed.header.stamp)
        speed.rotor_speed = float(x[0])
        self.publish_counted(self._speed_pub, speed)

        out = self.model.outputs(x, self._wind_speed, self.uncertainty)
        truth = self._truth_msg
        truth.header.stamp = speed.header.stamp
        (truth.rotor_speed, truth.generator_speed, truth.shaft_twist, truth.tower_displacement,
         truth.tower_velocity, truth.pitch_deg, truth.pitch_rate_deg,
         truth.generator_torque) = (float(v) for v in x)
        truth.wind_speed = self._wind_speed
        truth.relative_wind_speed = float(out['relative_wind_speed'])
        truth.tip_speed_ratio = float(out['tip_speed_ratio'])
        truth.power_coefficient = float(out['power_coefficient'])
        truth.aerodynamic_torque = float(out['aerodynamic_torque'])
        truth.aerodynamic_power = float(out['aerodynamic_power'])
        truth.thrust_force = float(out['thrust_force'])
        truth.electrical_power = float(out['electrical_power'])
        truth.rotor_friction_torque = float(out['rotor_friction_torque'])
        truth.generator_friction_torque = float(out['generator_friction_torque'])
        truth.disturbance = [float(v) for v in
                             self.model.uncertainty_term(x, stamp_ns * 1e-9, self.uncertainty)]
        truth.pitch_ref_deg = float(self._applied[0])
        truth.generator_torque_ref = float(self._applied[1])
        truth.command_saturated = self._saturated
        self.publish_counted(self._truth_pub, truth)


def main(argv=None):
    raise SystemExit(run_standalone('vswt-plant', 'plant', PlantNode, argv))


if __name__ == '__main__':
    main()

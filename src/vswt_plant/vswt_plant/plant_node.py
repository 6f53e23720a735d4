"""Plant node: the 8-state nonlinear turbine of eq. (22), stepped in lockstep.

Step ``k`` of the plant has two halves:

1. on ``/truth/wind`` stamped ``t_k`` (the true wind; the control side's ``/wind`` may be
   a measurement of it, docs/wind_measurement.md): publish the measurement
   ``/rotor_speed`` (y = x1, the only thing the control side ever sees) and the ground
   truth ``/truth/plant_state``;
2. on ``/command`` stamped ``t_k``: saturate it to the actuator limits and integrate
   x(t_k) -> x(t_k + T) with fixed-step RK4, command and wind held over the period
   (zero-order hold). Its next ``/rotor_speed`` is the proof it did; after the run's last
   step (parameter ``steps``, from the launcher) there is none, so the plant says it on
   ``/vswt/events`` (the clock's ``last_step_node`` waits for that word).

A state that is not finite stops the run with a fault naming the step.
"""

from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    StampedInputs,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, PlantState, RotorSpeed, Wind

from .steps import TRUTH_FIELDS, PlantStep


class PlantNode(LockstepMixin, Node):
    """Publishes ``/rotor_speed``, ``/truth/plant_state``; reads ``/truth/wind``, ``/command``.

    The plant itself is :class:`~vswt_plant.steps.PlantStep` (ROS-free, shared with the
    core engine); this node matches its inputs by stamp and publishes its outputs.
    """

    def __init__(self, setup: NodeSetup, name: str = 'plant'):
        Node.__init__(self, name, **sim_time_overrides())
        self.plant = PlantStep(setup)
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.sim = self.plant.sim
        self._inputs = StampedInputs(('wind', 'command'))
        self._next_ns = 0            # stamp of the step the plant is at
        self._measured = False       # measurement of _next_ns published, waiting for command
        self._speed_pub = self.step_publisher(RotorSpeed, topics.ROTOR_SPEED)
        self._truth_pub = self.step_publisher(PlantState, topics.PLANT_STATE)
        self._speed_msg = RotorSpeed()
        self._steps = self.params['steps']   # of the run (0: unknown)
        self._truth_msg = PlantState()
        self.step_subscription(Wind, topics.TRUE_WIND, self._on_wind)
        self.step_subscription(Command, topics.COMMAND, self._on_command)
        self.single_writer(topics.COMMAND)   # one controller steers the plant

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
                self._publish_measurement(stamp, float(got['wind'].wind_speed))
                self._measured = True
            got = self._inputs.take(stamp, ('command',))
            if got is None:
                return
            cmd = got['command']
            fault = self.plant.apply(stamp, cmd.pitch_ref_deg, cmd.generator_torque_ref,
                                     cmd.controller)
            self._measured = False
            self._next_ns = stamp + self.period_ns
            if fault is not None:
                self.fault(stamp, fault)
                return
            if stamp // self.period_ns + 1 == self._steps:
                self.last_step_done(stamp)      # the run's last integration was sound

    # -- outputs ------------------------------------------------------------------------
    def _publish_measurement(self, stamp_ns: int, wind_speed: float) -> None:
        rotor_speed, truth_values = self.plant.measure(stamp_ns, wind_speed)
        speed = self._speed_msg
        ns_to_stamp(stamp_ns, speed.header.stamp)
        speed.rotor_speed = rotor_speed
        self.publish_step(self._speed_pub, speed, stamp_ns)
        truth = self._truth_msg
        truth.header.stamp = speed.header.stamp
        for name, value in zip(TRUTH_FIELDS, truth_values, strict=False):
            setattr(truth, name, value)
        self.publish_step(self._truth_pub, truth, stamp_ns)


def main(argv=None):
    """Run the plant node (console script)."""
    raise SystemExit(run_standalone('vswt-plant', 'plant', PlantNode, argv))


if __name__ == '__main__':
    main()

"""Common shape of every controller node: inputs by stamp in, one Command per step out.

A controller node subscribes to the inputs its law needs (a subset of ``/rotor_speed``,
``/wind``, ``/state_estimate``, ``/disturbance_estimate``: never ``/truth/*``), and once
all of them have arrived for step ``t_k`` it calls :meth:`ControllerNode.compute` and
publishes ``/command`` stamped ``t_k``, saturated to the actuator limits of
``config/turbine.yaml``. Swapping controllers is swapping which node runs: the topics are
the same for all.
"""

from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    StampedInputs,
    ns_to_stamp,
    period_to_ns,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_interfaces.msg import Command, DisturbanceEstimate, RotorSpeed, StateEstimate, Wind

from .steps import INPUT_TOPICS, LawStep, input_values, saturate_output

#: input name -> (message type, topic); the topics are the law steps' own (INPUT_TOPICS)
INPUTS = {
    'rotor_speed': (RotorSpeed, INPUT_TOPICS['rotor_speed']),
    'wind': (Wind, INPUT_TOPICS['wind']),
    'state_estimate': (StateEstimate, INPUT_TOPICS['state_estimate']),
    'disturbance_estimate': (DisturbanceEstimate, INPUT_TOPICS['disturbance_estimate']),
}


class ControllerNode(LockstepMixin, Node):
    """Base class: subclasses name their law's ROS-free step (``step_class``).

    The law itself is a :class:`~vswt_controller.steps.LawStep` (shared with the core
    engine); the node gathers its inputs by stamp, calls it and publishes the command,
    clipped to the actuator limits (:func:`~vswt_controller.steps.saturate_output`).
    """

    step_class: type = LawStep

    def __init__(self, setup: NodeSetup, name: str):
        period_s = period_to_ns(setup.values['control_period']) * 1e-9
        self.core = self.step_class(setup, name, period_s)
        self.inputs = self.core.inputs
        try:
            Node.__init__(self, name, **sim_time_overrides())
            self.init_lockstep(setup)
        except BaseException:
            self.core.close()
            raise
        self.turbine = setup.turbine
        self.period_s = self.period_ns * 1e-9
        self._pending = StampedInputs(self.inputs)
        self._pub = self.step_publisher(Command, topics.COMMAND)
        self._msg = Command()
        self._msg.controller = name
        for key in self.inputs:
            msg_type, topic = INPUTS[key]
            self.step_subscription(msg_type, topic, self._make_callback(key))
            if topic == topics.ROTOR_SPEED:    # one plant measures the rotor
                self.single_writer(topic)

    def _make_callback(self, key):
        def callback(msg):
            stamp_ns = stamp_to_ns(msg.header.stamp)
            self._pending.put(key, stamp_ns, msg)
            got = self._pending.take(stamp_ns)
            if got is not None:
                self._step(stamp_ns, got)
        return callback

    def _step(self, stamp_ns, got):
        values = {key: input_values(key, msg) for key, msg in got.items()}
        pitch_ref_deg, torque_ref = self.compute(stamp_ns * 1e-9, values)
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        msg.pitch_ref_deg, msg.generator_torque_ref = saturate_output(
            self.turbine, pitch_ref_deg, torque_ref)
        self.publish_step(self._pub, msg, stamp_ns)

    def compute(self, time_s: float, inputs: dict) -> tuple[float, float]:
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.core.compute(time_s, inputs)

    def close(self) -> None:
        """Release the law's resources."""
        self.core.close()

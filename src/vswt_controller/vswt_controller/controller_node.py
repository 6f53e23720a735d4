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
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_interfaces.msg import Command, DisturbanceEstimate, RotorSpeed, StateEstimate, Wind

#: input name -> (message type, topic)
INPUTS = {
    'rotor_speed': (RotorSpeed, topics.ROTOR_SPEED),
    'wind': (Wind, topics.WIND),
    'state_estimate': (StateEstimate, topics.STATE_ESTIMATE),
    'disturbance_estimate': (DisturbanceEstimate, topics.DISTURBANCE_ESTIMATE),
}


class ControllerNode(LockstepMixin, Node):
    """Base class: subclasses set ``inputs`` and implement ``compute``."""

    inputs: tuple = ('rotor_speed',)

    def __init__(self, setup: NodeSetup, name: str):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.period_s = self.period_ns * 1e-9
        self._pending = StampedInputs(self.inputs)
        self._pub = self.step_publisher(Command, topics.COMMAND)
        self._msg = Command()
        self._msg.controller = name
        for key in self.inputs:
            msg_type, topic = INPUTS[key]
            self.step_subscription(msg_type, topic, self._make_callback(key))

    def _make_callback(self, key):
        def callback(msg):
            stamp_ns = stamp_to_ns(msg.header.stamp)
            self._pending.put(key, stamp_ns, msg)
            got = self._pending.take(stamp_ns)
            if got is not None:
                self._step(stamp_ns, got)
        return callback

    def _step(self, stamp_ns, got):
        pitch_ref_deg, torque_ref = self.compute(stamp_ns * 1e-9, got)
        t = self.turbine
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        msg.pitch_ref_deg = float(min(max(pitch_ref_deg, t.min_pitch_deg), t.max_pitch_deg))
        msg.generator_torque_ref = float(min(max(torque_ref, -t.max_generator_torque),
                                             t.max_generator_torque))
        self.publish_step(self._pub, msg, stamp_ns)

    def compute(self, time_s: float, inputs: dict) -> tuple[float, float]:
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        raise NotImplementedError

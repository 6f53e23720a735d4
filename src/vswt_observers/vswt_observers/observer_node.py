"""Common shape of the observer nodes: stamped inputs in, one estimate per step out.

An observer node needs, for step t_k, some inputs stamped t_k (``current``) and, for
k >= 1, some stamped t_{k-1} (``previous``: always the ``/command`` the plant held over
[t_{k-1}, t_k), saturated here exactly as the plant does). Once they are all there it
calls :meth:`ObserverNode.start` (k = 0) or :meth:`ObserverNode.advance` (k >= 1), checks
the estimate is finite (else the run stops with a fault) and publishes it with
:meth:`ObserverNode.publish_estimate`. Inputs are matched by
header stamp, never by arrival.
"""

import numpy as np
from rclpy.node import Node

from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    StampedInputs,
    sim_time_overrides,
    stamp_to_ns,
)

from .steps import estimate_fault, held_command


class ObserverNode(LockstepMixin, Node):
    """Base class: subclasses call :meth:`subscribe_inputs` and implement the hooks."""

    #: Prefix of the fault reasons (the observer's name).
    kind = 'observer'

    def __init__(self, setup: NodeSetup, name: str):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.period_s = self.period_ns * 1e-9
        self._next_ns = 0
        self.wind_prev = float('nan')     # v(t_{k-1}), held over the step being integrated

    def subscribe_inputs(self, current: dict, previous: dict) -> None:
        """Subscribe to ``{key: (message type, topic)}`` inputs of t_k and of t_{k-1}."""
        self._current = tuple(current)
        self._previous = tuple(previous)
        self._inputs = StampedInputs(self._current + self._previous)
        for key, (msg_type, topic) in {**current, **previous}.items():
            self.step_subscription(msg_type, topic, self._callback(key))

    def _callback(self, key):
        def callback(msg):
            self._inputs.put(key, stamp_to_ns(msg.header.stamp), msg)
            self._advance_pipeline()
        return callback

    def _ready(self, stamp: int, prev: int) -> bool:
        get = self._inputs.get
        if any(get(stamp, key) is None for key in self._current):
            return False
        return stamp == 0 or all(get(prev, key) is not None for key in self._previous)

    def _advance_pipeline(self) -> None:
        while not self.finished:
            stamp = self._next_ns
            prev = stamp - self.period_ns
            if not self._ready(stamp, prev):
                return
            now = self._inputs.take(stamp, self._current)
            if stamp == 0:
                estimate = self.start(now)
            else:
                before = self._inputs.take(prev, self._previous)
                cmd = before['command']
                u = held_command(self.turbine, cmd.pitch_ref_deg, cmd.generator_torque_ref)
                estimate = self.advance(now, before, u)
                self._inputs.drop_before(stamp)
            if 'wind' in now:
                self.wind_prev = float(now['wind'].wind_speed)
            fault = estimate_fault(self.kind, stamp, self.period_ns, estimate)
            if fault is not None:
                self.fault(stamp, fault)
                return
            self.publish_estimate(stamp, estimate)
            self._next_ns = stamp + self.period_ns

    # ------------------------------------------------------------------ hooks
    def start(self, now: dict) -> np.ndarray:
        """Estimate at t = 0 from the inputs of t_0."""
        raise NotImplementedError

    def advance(self, now: dict, before: dict, command: np.ndarray) -> np.ndarray:
        """Estimate at t_k from the inputs of t_k, of t_{k-1} and the saturated command."""
        raise NotImplementedError

    def publish_estimate(self, stamp_ns: int, estimate: np.ndarray) -> None:
        """Publish the estimate of step ``stamp_ns`` (with :meth:`publish_step`)."""
        raise NotImplementedError

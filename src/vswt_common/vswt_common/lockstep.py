"""The lockstep contract every vswt node follows: the data is the acknowledgement.

One simulation step ``k`` (time ``t_k = k * control_period``) goes like this:

1. the clock publishes ``/clock`` = ``t_k``;
2. each node, once it has every input it needs for step ``k`` (matched by header stamp,
   never by arrival time), computes and publishes its outputs stamped ``t_k``. That is all
   a node does: no acknowledgement, no count, nothing vswt-specific, so any ROS 2 node
   that answers inputs stamped ``t_k`` with outputs stamped ``t_k`` takes part;
3. the clock starts step ``k + 1`` when the last topic of the chain, ``/command`` of
   ``t_k``, has arrived (the plant cannot publish ``/rotor_speed`` of ``t_{k+1}`` before it
   integrated that command) and the recorder holds every expected message up to step
   ``k + 1 - recorder_window``.

Work is driven by messages, never by sim-time timers, so a run's results do not depend on
machine load, scheduling or where the processes run. Readiness before step 0 is judged by
the clock from the ROS graph (matched endpoints), so a node announces nothing.

This module is what the contract needs of a vswt node (:class:`LockstepMixin`): volatile
subscriptions that drop a repeated stamp, publishers that keep the first steps' outputs
to answer the clock's re-offer of a start-up step (:meth:`LockstepMixin.publish_step`),
and faults on ``/vswt/events``. The rest lives beside it: :mod:`.runner` (a node in its own
process, ``vswt-*`` console scripts), :mod:`.executor` (the executor and its spin loop)
and :mod:`.local_bus` (delivery between the nodes of one process, composed runs).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any

from . import schemas, topics
from .config import (
    ConfigError,
    ParamsFile,
    merged_parameters,
    sub_mapping,
    validate_node_parameters,
)
from .rclpy_private import take_over_sim_time
from .simtime import NS_PER_S, period_to_ns


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int, stamp=None):
    """Integer nanoseconds -> builtin_interfaces/Time (filled in place if given)."""
    if stamp is None:
        from builtin_interfaces.msg import Time
        stamp = Time()
    stamp.sec, stamp.nanosec = divmod(int(ns), NS_PER_S)
    return stamp


def leading_stamp_ns(data: bytes) -> int | None:
    """Sim time [ns] at the start of a CDR payload (encapsulation, int32 sec, uint32 ns).

    The stamp of a serialized message that begins with a Header or a Time (every vswt
    message, ``/clock``), read without deserializing it; None for a payload too short.
    """
    if len(data) < 12:
        return None
    sec, nsec = struct.unpack_from('<iI' if data[1] in (1, 3) else '>iI', data, 4)
    return sec * NS_PER_S + nsec


class NodeSetup:
    """Validated parameters of one node, computed before the rclpy node exists."""

    def __init__(self, node_name: str, sources: Sequence[ParamsFile]):
        self.node_name = node_name
        self.values = validate_node_parameters(
            node_name, sources, schemas.schema_for(node_name),
            known_elsewhere=schemas.all_parameter_names(), prefixes_elsewhere=('turbine.',))
        self.turbine = None
        if node_name in schemas.USES_TURBINE:
            from .turbine import TurbineParameters
            merged, origin = merged_parameters(sources, node_name)
            mapping = sub_mapping(merged, 'turbine')
            if not mapping:
                raise ConfigError(f'node {node_name!r}: no turbine parameters; pass '
                                  f'--params-file config/turbine.yaml')
            try:
                self.turbine = TurbineParameters.from_mapping(mapping)
            except ValueError as exc:
                raise ConfigError(_with_origin(str(exc), origin)) from None


def _with_origin(message: str, origin: dict[str, str]) -> str:
    """``message`` prefixed with the file of the first ``turbine.<key>`` it names."""
    import re
    for key in re.findall(r'turbine\.[A-Za-z0-9_.]*[A-Za-z0-9_]', message):
        if key in origin:
            return f'{origin[key].split(" [", 1)[0]}: {message}'
    return message


#: Steps whose outputs a node keeps to send again when an input of theirs comes again: the
#: clock re-offers steps 0 and 1 if start-up discovery lost a sample (see the clock).
REOFFERED_STEPS = 2


if TYPE_CHECKING:
    # the mixin is always combined with an rclpy Node (``class X(LockstepMixin, Node)``);
    # for the type checker it is one, so that its calls of the Node's methods are checked
    from rclpy.node import Node as _NodeBase
else:
    _NodeBase = object


class LockstepMixin(_NodeBase):
    """What the lockstep contract needs of an rclpy Node: stamped inputs, outputs, faults."""

    def init_lockstep(self, setup: NodeSetup):
        """Set up the step bookkeeping of the node from its ``setup``."""
        from vswt_interfaces.msg import StepAck
        self.setup = setup
        self.params = setup.values
        self.period_ns = period_to_ns(self.params['control_period'])
        self._step_ack_type = StepAck
        self._event_pub = self.create_publisher(StepAck, topics.EVENTS, topics.event_qos())
        self._node_name = self.get_name()
        self._sim_ns = -1                  # latest step stamp seen (sim time)
        self._sim_set_ns = -1              # what the ROS clock was last set to
        self._sim_clocks = take_over_sim_time(self)
        self._kept: dict[int, list] = {}   # stamp -> [(publisher, copy)] of the first steps
        self._keep_below_ns = REOFFERED_STEPS * self.period_ns
        self._copiers: dict = {}
        self.faulted = False               # after a fault the node takes no more input
        self.finished = False
        self.exit_code = 0
        from .descriptors import declare_all
        declare_all(self, self.params, schemas.schema_for(setup.node_name))
        watch_run_end(self)

    # -- inputs ---------------------------------------------------------------------
    def step_subscription(self, msg_type, topic: str, callback: Callable):
        """Subscribe a lockstep input: reliable, volatile (any reliable publisher matches).

        A message whose stamp is not newer than the last one of this input is a repeat
        (the clock re-offered a start-up step): it is not passed on, and the node sends
        again what it published for that stamp (except on ``/command``, which closes the
        loop: answering it would ping-pong). On a node on sim time (``use_sim_time``) the
        input's stamp also moves the node's ROS clock: ``get_clock().now()`` reads ``t_k``
        from the first input of step ``k`` on (set when asked for: it costs tens of
        microseconds and nothing in the step needs it).
        """
        stamp_of = _clock_stamp if topic == topics.CLOCK else _header_stamp
        answer = topic != topics.COMMAND
        last = [-1]
        inner = callback

        def on_message(msg):
            if self.faulted:
                return                     # the run is stopping: nothing more from here
            stamp = stamp_of(msg)
            ns = stamp.sec * NS_PER_S + stamp.nanosec
            if ns <= last[0]:
                if answer and ns in self._kept:
                    self._send_again(ns)
                return
            last[0] = ns
            if ns > self._sim_ns:
                self._sim_ns = ns
            inner(msg)

        return self.create_subscription(msg_type, topic, on_message, topics.input_qos())

    def single_writer(self, topic: str) -> None:
        """Stop the run (a fault) if ``topic`` ever has more than one publisher.

        For the loop topics this node reads (the plant: ``/command``; a controller:
        ``/rotor_speed``): the ROS graph is looked at every
        :data:`vswt_common.writers.WRITER_CHECK_S` wall seconds (:mod:`vswt_common.writers`).
        """
        import os

        from rclpy.clock import Clock, ClockType

        from .writers import WRITER_CHECK_S, WRITER_NAME_WAIT_S, names_known, stray_writers
        domain = os.environ.get('ROS_DOMAIN_ID')
        unnamed_checks = [0]       # looks at a second writer whose name is not known yet

        def check() -> None:
            if self.faulted or self.finished:
                return
            writers = [(i.endpoint_gid, i.node_namespace, i.node_name)
                       for i in self.get_publishers_info_by_topic(topic)]
            problem = stray_writers(topic, writers, domain)
            if not problem:
                return
            if not names_known(writers) and \
                    unnamed_checks[0] * WRITER_CHECK_S < WRITER_NAME_WAIT_S:
                unnamed_checks[0] += 1       # its node's name is on its way: name it
                return
            self.fault(self._sim_ns, problem)

        self.create_timer(WRITER_CHECK_S, check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def get_clock(self):
        """Return the node's clock; on sim time, first brought to the latest step's stamp."""
        if getattr(self, '_sim_clocks', None) and self._sim_ns > self._sim_set_ns:
            from rclpy.clock_type import ClockType
            from rclpy.time import Time
            self._sim_set_ns = self._sim_ns
            now = Time(nanoseconds=self._sim_ns, clock_type=ClockType.ROS_TIME)
            for clock in self._sim_clocks:
                clock.set_ros_time_override(now)
        return super().get_clock()

    def step_publisher(self, msg_type, topic: str):
        """Return a publisher of ``topic`` with the step QoS."""
        return self.create_publisher(msg_type, topic, topics.step_qos())

    def step_index(self, stamp_ns: int) -> int:
        """Return the step number of ``stamp_ns``."""
        return stamp_ns // self.period_ns

    # -- outputs --------------------------------------------------------------------
    def publish_step(self, publisher, msg, stamp_ns: int) -> None:
        """Publish ``msg``, an output of step ``stamp_ns`` (kept for a re-offer if early)."""
        publisher.publish(msg)
        if stamp_ns < self._keep_below_ns:
            copier = self._copiers.get(type(msg))
            if copier is None:
                from .local_bus import message_copier
                copier = self._copiers[type(msg)] = message_copier(type(msg))
            self._kept.setdefault(stamp_ns, []).append((publisher, copier(msg)))

    def _send_again(self, stamp_ns: int) -> None:
        for publisher, msg in self._kept.get(stamp_ns, ()):
            publisher.publish(msg)

    def fault(self, stamp_ns: int, reason: str) -> None:
        """Stop the run: publish a FAULT naming ``reason`` on ``/vswt/events`` and log it.

        The node takes no more input after it (the clock may have started the next step
        before the fault reached it; nothing computed from a faulted state goes out).
        """
        self.get_logger().error(reason)
        self.faulted = True
        msg = self._step_ack_type()
        ns_to_stamp(max(stamp_ns, 0), msg.header.stamp)
        msg.kind = self._step_ack_type.FAULT
        msg.step = max(0, stamp_ns // self.period_ns)
        msg.node = self._node_name
        msg.error = reason
        self._event_pub.publish(msg)


    def last_step_done(self, stamp_ns: int) -> None:
        """Say on ``/vswt/events`` that the work on the run's last step is over (no fault).

        For a node whose work on a step goes on after its last output of it (the plant
        integrates the last command): the clock's ``last_step_node`` ends the run only
        after this word, so a fault of that work is still seen. One message per run.
        """
        msg = self._step_ack_type()
        ns_to_stamp(max(stamp_ns, 0), msg.header.stamp)
        msg.kind = self._step_ack_type.STEP_DONE
        msg.step = max(0, stamp_ns // self.period_ns)
        msg.node = self._node_name
        self._event_pub.publish(msg)


def _clock_stamp(msg):
    return msg.clock


def _header_stamp(msg):
    return msg.header.stamp


def watch_run_end(node) -> None:
    """Make ``node`` finish (exit its process cleanly) when the clock ends the run."""
    from vswt_interfaces.msg import StepAck

    def on_run_end(msg) -> None:
        node.finished = True

    node.create_subscription(StepAck, topics.RUN_END, on_run_end, topics.event_qos())


def sim_time_overrides():
    """Node kwargs that put a node on the simulation clock (``use_sim_time``)."""
    from rclpy.parameter import Parameter
    return {'parameter_overrides': [Parameter('use_sim_time', Parameter.Type.BOOL, True)]}


class StampedInputs:
    """Messages of several inputs, grouped by header stamp (ns), taken when complete."""

    def __init__(self, names: Iterable[str]):
        self.names = tuple(names)
        self._pending: dict[int, dict[str, Any]] = {}

    def put(self, name: str, stamp_ns: int, msg) -> None:
        """Store ``msg`` as input ``name`` of ``stamp_ns``."""
        self._pending.setdefault(stamp_ns, {})[name] = msg

    def take(self, stamp_ns: int, names: Iterable[str] | None = None):
        """Remove and return ``{name: msg}`` of ``stamp_ns`` if all ``names`` are there."""
        names = self.names if names is None else tuple(names)
        got = self._pending.get(stamp_ns)
        if got is None or any(n not in got for n in names):
            return None
        taken = {n: got.pop(n) for n in names}
        if not got:
            del self._pending[stamp_ns]
        return taken

    def get(self, stamp_ns: int, name: str):
        """Return input ``name`` of ``stamp_ns``, or None."""
        return self._pending.get(stamp_ns, {}).get(name)

    def drop_before(self, stamp_ns: int) -> None:
        """Drop the inputs of the steps before ``stamp_ns``."""
        for k in [k for k in self._pending if k < stamp_ns]:
            del self._pending[k]

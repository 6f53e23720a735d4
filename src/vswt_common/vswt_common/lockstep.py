"""The lockstep handshake every vswt node takes part in: the node base.

One simulation step ``k`` (time ``t_k = k * control_period``) goes like this:

1. the clock publishes ``/clock`` = ``t_k``;
2. each node, once it has every input it needs for step ``k`` (matched by header stamp,
   never by arrival time), computes, publishes its outputs stamped ``t_k`` and then a
   :class:`StepAck` ``STEP_DONE`` on ``/vswt/step_ack`` that lists how many messages it
   published on which topic;
3. the clock starts step ``k + 1`` only when every expected node has acknowledged ``k``
   (and the recorder has caught up to within its window).

Work is driven by messages, never by sim-time timers, so a run's results do not depend on
machine load, scheduling or where the processes run. Before step 0 each node announces
itself on ``/vswt/ready`` (a wall-clock timer, as sim time does not move yet) once each of
its subscriptions is matched to a publisher; the clock waits for all of them.

The rest of the machinery lives beside it: :mod:`.runner` (a node in its own process,
``vswt-*`` console scripts), :mod:`.executor` (the executor and its spin loop) and
:mod:`.local_bus` (delivery between the nodes of one process, composed runs).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from . import schemas, topics
from .config import (
    ConfigError,
    ParamsFile,
    merged_parameters,
    sub_mapping,
    validate_node_parameters,
)

NS_PER_S = 1_000_000_000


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


def period_to_ns(period_s: float) -> int:
    """Control period in integer nanoseconds (the step grid is exact in ns)."""
    ns = int(round(period_s * NS_PER_S))
    if ns <= 0:
        raise ConfigError(f'control_period = {period_s!r} s is below 1 ns; use a positive period')
    return ns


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


class LockstepMixin:
    """Step bookkeeping for an rclpy Node: counted publishing, acks, readiness, faults."""

    def init_lockstep(self, setup: NodeSetup):
        """Set up the step bookkeeping of the node from its ``setup``."""
        from rclpy.clock import Clock, ClockType

        from vswt_interfaces.msg import StepAck
        self.setup = setup
        self.params = setup.values
        self.period_ns = period_to_ns(self.params['control_period'])
        self._step_ack_type = StepAck
        self._ack_pub = self.create_publisher(StepAck, topics.STEP_ACK, topics.step_qos())
        self._ready_pub = self.create_publisher(StepAck, topics.READY, topics.ready_qos())
        self._ack_msg = StepAck()          # filled in place for every acknowledgement
        self._node_name = self.get_name()
        self._topic_names: dict = {}       # publisher -> its topic name
        self._counts: dict[str, int] = {}
        self._sim_ns = -1                  # latest step stamp seen (sim time)
        self._sim_set_ns = -1              # what the ROS clock was last set to
        self._sim_clocks = _take_over_sim_time(self)
        self._required_subs: list = []
        self._started = False
        self.finished = False
        self.exit_code = 0
        for name, value in self.params.items():
            self.declare_parameter(name, value, ignore_override=True)
        watch_run_end(self)
        self._ready_timer = self.create_timer(0.2, self._announce_ready,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- inputs ---------------------------------------------------------------------
    def step_subscription(self, msg_type, topic: str, callback: Callable):
        """Subscribe a lockstep input: reliable, transient-local, and waited for before step 0.

        On a node on sim time (``use_sim_time``), the input's stamp also moves the node's
        ROS clock: ``get_clock().now()`` reads ``t_k`` from the first input of step ``k``
        on (what a ``/clock`` subscription of rclpy's TimeSource would give, without one
        more ``/clock`` reader per node; the clock is set when it is asked for, as setting
        it costs tens of microseconds and nothing in the step needs it).
        """
        if self._sim_clocks:
            inner = callback
            stamp_of = _clock_stamp if topic == topics.CLOCK else _header_stamp

            def callback(msg):
                stamp = stamp_of(msg)
                ns = stamp.sec * NS_PER_S + stamp.nanosec
                if ns > self._sim_ns:
                    self._sim_ns = ns
                inner(msg)
        sub = self.create_subscription(msg_type, topic, callback, topics.step_qos())
        self._required_subs.append(sub)
        return sub

    def get_clock(self):
        """Return the node's clock; on sim time, first brought to the latest step's stamp."""
        if getattr(self, '_sim_ns', -1) > getattr(self, '_sim_set_ns', -1):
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
    def publish_counted(self, publisher, msg) -> None:
        """Publish ``msg`` and count it for the step acknowledgement."""
        publisher.publish(msg)
        name = self._topic_names.get(publisher)
        if name is None:
            name = self._topic_names[publisher] = publisher.topic_name
        counts = self._counts
        counts[name] = counts.get(name, 0) + 1

    def _ack(self, kind: int, stamp_ns: int, error: str = '', publisher=None):
        msg = self._ack_msg
        stamp = msg.header.stamp
        stamp.sec, stamp.nanosec = divmod(stamp_ns, NS_PER_S)
        msg.kind = kind
        msg.step = max(0, stamp_ns // self.period_ns)
        msg.node = self._node_name
        msg.topics = list(self._counts)
        msg.counts = list(self._counts.values())
        msg.error = error
        (publisher or self._ack_pub).publish(msg)

    def step_done(self, stamp_ns: int) -> None:
        """Acknowledge step ``stamp_ns`` with the counts published during it."""
        self._started = True
        self._ack(self._step_ack_type.STEP_DONE, stamp_ns)
        self._counts.clear()

    def fault(self, stamp_ns: int, reason: str) -> None:
        """Stop the run: publish a FAULT naming ``reason`` and log it."""
        self.get_logger().error(reason)
        self._ack(self._step_ack_type.FAULT, stamp_ns, reason)
        self._counts.clear()

    def inputs_matched(self) -> bool:
        """Tell whether every required input has a publisher."""
        return all(sub.get_publisher_count() > 0 for sub in self._required_subs)

    def _announce_ready(self):
        if self._started:
            self._ready_timer.cancel()
            return
        if self.inputs_matched():
            self._ack(self._step_ack_type.READY, 0, publisher=self._ready_pub)


def _clock_stamp(msg):
    return msg.clock


def _header_stamp(msg):
    return msg.header.stamp


def _take_over_sim_time(node) -> list:
    """Return a sim-time node's ROS clocks, with rclpy's own ``/clock`` subscription removed.

    Lockstep inputs carry the step's stamp, so :meth:`LockstepMixin.step_subscription` sets
    the clock from them; rclpy's TimeSource would add one more ``/clock`` reader per node
    (a DDS delivery and a Python callback every step). Empty for a node on wall time.
    """
    source = getattr(node, '_time_source', None)
    if source is None or not source.ros_time_is_active:
        return []
    sub = getattr(source, '_clock_sub', None)
    if sub is not None:
        node.destroy_subscription(sub)
        source._clock_sub = None
    return list(getattr(source, '_associated_clocks', ()))


def watch_run_end(node) -> None:
    """Make ``node`` finish (exit its process cleanly) when the clock ends the run."""
    from vswt_interfaces.msg import StepAck

    def on_run_end(msg) -> None:
        node.finished = True

    node.create_subscription(StepAck, topics.RUN_END, on_run_end, topics.step_qos())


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

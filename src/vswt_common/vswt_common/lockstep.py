"""The lockstep handshake every vswt node takes part in, and the node runner.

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
"""

from __future__ import annotations

import os
import signal
import sys
import time
from typing import Any, Callable, Iterable, Sequence

import yaml

from . import topics
from .config import ConfigError, ParamsFile, load_params_file, merged_parameters, \
    validate_node_parameters, sub_mapping
from . import schemas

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


def parse_ros_args(argv: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Find ``--params-file F`` and ``-p name:=value`` among the ``--ros-args`` of argv."""
    files: list[str] = []
    overrides: list[tuple[str, str]] = []
    in_ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--':
            in_ros = False
        elif in_ros and arg == '--params-file' and i + 1 < len(args):
            files.append(args[i + 1])
            i += 1
        elif in_ros and arg in ('-p', '--param') and i + 1 < len(args):
            name, sep, value = args[i + 1].partition(':=')
            if not sep:
                raise ConfigError(f'bad parameter override {args[i + 1]!r}; write -p name:=value')
            overrides.append((name, value))
            i += 1
        i += 1
    return files, overrides


def load_parameter_sources(argv: Sequence[str]) -> list[ParamsFile]:
    """The parameter files of argv, and its ``-p`` overrides as a last pseudo-file."""
    files, overrides = parse_ros_args(argv)
    sources = [load_params_file(f) for f in files]
    if overrides:
        sources.append(ParamsFile('-p', {'/**': {n: yaml.safe_load(v) for n, v in overrides}}))
    return sources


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
            merged, _ = merged_parameters(sources, node_name)
            mapping = sub_mapping(merged, 'turbine')
            if not mapping:
                raise ConfigError(f'node {node_name!r}: no turbine parameters; pass '
                                  f'--params-file config/turbine.yaml')
            try:
                self.turbine = TurbineParameters.from_mapping(mapping)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None


class LockstepMixin:
    """Step bookkeeping for an rclpy Node: counted publishing, acks, readiness, faults."""

    def init_lockstep(self, setup: NodeSetup):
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
        """A lockstep input: reliable, transient-local, and waited for before step 0.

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
        """The node's clock; on sim time, first brought to the latest step's stamp."""
        if getattr(self, '_sim_ns', -1) > getattr(self, '_sim_set_ns', -1):
            from rclpy.clock_type import ClockType
            from rclpy.time import Time
            self._sim_set_ns = self._sim_ns
            now = Time(nanoseconds=self._sim_ns, clock_type=ClockType.ROS_TIME)
            for clock in self._sim_clocks:
                clock.set_ros_time_override(now)
        return super().get_clock()

    def step_publisher(self, msg_type, topic: str):
        return self.create_publisher(msg_type, topic, topics.step_qos())

    def step_index(self, stamp_ns: int) -> int:
        return stamp_ns // self.period_ns

    # -- outputs --------------------------------------------------------------------
    def publish_counted(self, publisher, msg) -> None:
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
    """The ROS clocks of a node on sim time, with rclpy's own ``/clock`` subscription removed.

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


def make_executor(nodes: Iterable, kind: str | None = None):
    """The executor vswt spins with: rclpy's EventsExecutor unless VSWT_EXECUTOR=single.

    With more than one node (a composed run) the nodes also get a :class:`LocalBus`
    (``VSWT_LOCAL_BUS=0`` turns it off), which :func:`spin_until_finished` drains.
    """
    nodes = list(nodes)
    kind = kind or os.environ.get('VSWT_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    elif kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    else:
        raise ConfigError(f'VSWT_EXECUTOR={kind!r} is unknown; use "events" or "single"')
    for node in nodes:
        executor.add_node(node)
    if len(nodes) > 1 and os.environ.get('VSWT_LOCAL_BUS', '1') != '0':
        _BUSES[id(executor)] = LocalBus(nodes)
    return executor


#: id(executor) -> its LocalBus (rclpy's EventsExecutor takes no extra attributes).
_BUSES: dict = {}


class LocalBus:
    """Message delivery between the nodes of one process, without DDS (composed runs).

    Every publisher of the nodes is wrapped: a message whose matched subscriptions all
    belong to these nodes goes straight into a FIFO queue, one entry per subscription,
    as a copy made at publish time (a raw subscription, i.e. the recorder, gets the CDR
    bytes of :func:`rclpy.serialization.serialize_message`); :func:`spin_until_finished`
    calls the callbacks in queue order. A topic with any subscription elsewhere (another
    process), or none at all, is published through DDS as usual, so the graph, the QoS,
    discovery and the recorder's view of the topics are unchanged; only the per-message
    cost of the middleware (serialize, write, take, deserialize, executor dispatch) goes.
    Lockstep makes the order deterministic either way: inputs are matched by stamp.
    """

    #: rclpy's own topics, never routed.
    SKIP = ('/rosout', '/parameter_events')

    def __init__(self, nodes: Sequence):
        from collections import deque
        self.nodes = list(nodes)
        self.names = {(n.get_namespace(), n.get_name()) for n in self.nodes}
        self.queue = deque()
        self.delivered = 0
        self._routes: dict = {}      # publisher -> (matched count, route or None)
        self._copiers: dict = {}
        for node in self.nodes:
            for pub in list(node.publishers):
                if pub.topic_name not in self.SKIP:
                    self._wrap(node, pub)

    def _wrap(self, node, pub) -> None:
        from rclpy.serialization import serialize_message
        original = pub.publish

        def publish(msg) -> None:
            matched = pub.get_subscription_count()
            cached = self._routes.get(pub)
            route = cached[1] if cached is not None and cached[0] == matched \
                else self._route(node, pub, matched)
            if route is None or isinstance(msg, (bytes, bytearray, memoryview)):
                original(msg)
                return
            data = None
            append = self.queue.append
            for callback, raw, copier in route:
                if raw:
                    if data is None:
                        data = copier(serialize_message(msg))
                    append((callback, data))
                else:
                    append((callback, copier(msg)))

        pub.publish = publish

    def _route(self, node, pub, matched: int):
        """(callback, raw, copier) of every local subscription of pub's topic, or None."""
        from rclpy.subscription import Subscription
        topic = pub.topic_name
        route = []
        for n in self.nodes:
            for sub in n.subscriptions:
                if sub.topic_name != topic:
                    continue
                if sub._callback_type != Subscription.CallbackType.MessageOnly:
                    route = None
                    break
                if sub.raw:
                    cleaner = self._cleaner(pub.msg_type)
                    if cleaner is None:
                        route = None
                        break
                    route.append((sub.callback, True, cleaner))
                else:
                    route.append((sub.callback, False, self._copier(pub.msg_type)))
            if route is None:
                break
        if route is not None:
            infos = node.get_subscriptions_info_by_topic(topic)
            local = all((i.node_namespace, i.node_name) in self.names for i in infos)
            if not (matched > 0 and local and len(infos) == matched == len(route)):
                route = None
        self._routes[pub] = (matched, route)
        return route

    def _cleaner(self, msg_type):
        key = ('clean', msg_type)
        if key not in self._copiers:
            self._copiers[key] = cdr_padding_cleaner(msg_type)
        return self._copiers[key]

    def _copier(self, msg_type):
        copier = self._copiers.get(msg_type)
        if copier is None:
            copier = self._copiers[msg_type] = message_copier(msg_type)
        return copier

    def drain(self, budget_s: float = 0.002) -> None:
        """Deliver queued messages for up to about ``budget_s`` (or until the queue is empty)."""
        queue = self.queue
        popleft = queue.popleft
        deadline = time.monotonic() + budget_s
        n = 0
        while queue:
            callback, msg = popleft()
            callback(msg)
            n += 1
            if not n & 63 and time.monotonic() > deadline:
                break
        self.delivered += n


def message_copier(msg_type) -> Callable:
    """A function returning a copy of a ``msg_type`` message (nested messages copied too).

    Copies the slots one by one (no ``__init__``, no serialization): a few microseconds for
    a vswt message. Arrays are copied; strings and numbers are immutable.
    """
    import array
    from rosidl_parser.definition import AbstractNestedType, NamespacedType
    slots = [s for s in msg_type.__slots__ if s != '_check_fields']
    plain, nested, arrays = [], [], []
    for slot, kind in zip(slots, msg_type.SLOT_TYPES):
        if isinstance(kind, NamespacedType):
            module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
            nested.append((slot, message_copier(getattr(module, kind.name))))
        elif isinstance(kind, AbstractNestedType):
            if isinstance(kind.value_type, NamespacedType):
                module = __import__('.'.join(kind.value_type.namespaces),
                                    fromlist=[kind.value_type.name])
                inner = message_copier(getattr(module, kind.value_type.name))
                nested.append((slot, lambda seq, inner=inner: [inner(m) for m in seq]))
            else:
                arrays.append(slot)
        else:
            plain.append(slot)
    new = msg_type.__new__
    setter = object.__setattr__
    import copy as _copy

    def copy(msg):
        out = new(msg_type)
        setter(out, '_check_fields', False)
        for slot in plain:
            setter(out, slot, getattr(msg, slot))
        for slot in arrays:
            value = getattr(msg, slot)
            setter(out, slot, value.copy() if hasattr(value, 'copy') else
                   (array.array(value.typecode, value) if isinstance(value, array.array)
                    else _copy.copy(value)))
        for slot, inner in nested:
            setter(out, slot, inner(getattr(msg, slot)))
        return out

    return copy


_PRIMITIVE_SIZES = {
    'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1, 'int16': 2, 'uint16': 2,
    'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8, 'uint64': 8, 'double': 8,
}


def _cdr_plan(msg_type):
    """The field layout of ``msg_type`` as CDR walking steps, or None if not supported.

    Steps: ('p', size, count) primitives, ('s',) a string, ('S', size) a sequence of
    primitives, ('SS',) a sequence of strings, ('M', plan, count) nested messages.
    Neighbouring primitives of one size are merged (no padding between them).
    """
    from rosidl_parser.definition import (AbstractSequence, AbstractString, Array, BasicType,
                                          NamespacedType)

    def nested(kind):
        module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
        return _cdr_plan(getattr(module, kind.name))

    plan = []
    for kind in msg_type.SLOT_TYPES:
        count = 1
        if isinstance(kind, Array):
            count, kind = kind.size, kind.value_type
            if not isinstance(kind, BasicType):
                return None
        if isinstance(kind, BasicType):
            size = _PRIMITIVE_SIZES.get(kind.typename)
            if size is None:
                return None
            if plan and plan[-1][0] == 'p' and plan[-1][1] == size:
                plan[-1] = ('p', size, plan[-1][2] + count)
            else:
                plan.append(('p', size, count))
        elif isinstance(kind, AbstractString) and type(kind).__name__.endswith('String') \
                and 'WString' not in type(kind).__name__:
            plan.append(('s',))
        elif isinstance(kind, NamespacedType):
            inner = nested(kind)
            if inner is None:
                return None
            plan.extend(inner)
        elif isinstance(kind, AbstractSequence):
            value = kind.value_type
            if isinstance(value, BasicType) and value.typename in _PRIMITIVE_SIZES:
                plan.append(('S', _PRIMITIVE_SIZES[value.typename]))
            elif isinstance(value, AbstractString) and 'WString' not in type(value).__name__:
                plan.append(('SS',))
            elif isinstance(value, NamespacedType):
                inner = nested(value)
                if inner is None:
                    return None
                plan.append(('M', inner))
            else:
                return None
        else:
            return None
    return plan


def cdr_padding_cleaner(msg_type):
    """A function zeroing the alignment padding of a serialized ``msg_type`` (plain CDR).

    :func:`rclpy.serialization.serialize_message` leaves the padding between fields
    uninitialized; DDS sends zeros there. Cleaning makes the bytes a local delivery gives
    the recorder the bytes DDS gives it. Returns None for a type it cannot walk.
    """
    import struct
    plan = _cdr_plan(msg_type)
    if plan is None:
        return None
    u32 = struct.Struct('<I').unpack_from

    def walk(data, plan, pos, pads):
        for step in plan:
            op = step[0]
            if op == 'p':
                size = step[1]
                pad = -pos % size
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                pos += size * step[2]
            elif op == 's':
                pad = -pos % 4
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                pos += 4 + u32(data, 4 + pos)[0]
            else:
                pad = -pos % 4
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                n = u32(data, 4 + pos)[0]
                pos += 4
                if op == 'S':
                    size = step[1]
                    if n and size > 4:
                        pad = -pos % size
                        if pad:
                            pads.append((pos, pad))
                            pos += pad
                    pos += n * size
                elif op == 'SS':
                    for _ in range(n):
                        pad = -pos % 4
                        if pad:
                            pads.append((pos, pad))
                            pos += pad
                        pos += 4 + u32(data, 4 + pos)[0]
                else:
                    for _ in range(n):
                        pos = walk(data, step[1], pos, pads)
        return pos

    def clean(data: bytes) -> bytes:
        if len(data) < 4 or data[0] != 0 or data[1] != 1:
            return data                     # not little-endian plain CDR: leave as is
        pads: list = []
        try:
            end = walk(data, plan, 0, pads)
        except struct.error:
            return data
        if 4 + end != len(data):
            return data                     # a layout we did not expect: leave as is
        dirty = [(p, n) for p, n in pads if any(data[4 + p:4 + p + n])]
        if not dirty:
            return data
        out = bytearray(data)
        for p, n in dirty:
            out[4 + p:4 + p + n] = bytes(n)
        return bytes(out)

    return clean


def spin_loop_once(executor, timeout_sec: float = 0.1) -> None:
    """One turn of vswt's spin loop: deliver what the local bus holds (then let DDS events
    and timers in without waiting), or dispatch what DDS has, waiting up to ``timeout_sec``."""
    bus = _BUSES.get(id(executor))
    if bus is not None and bus.queue:
        bus.drain()
        executor.spin_once(timeout_sec=0.0)
    else:
        executor.spin_once(timeout_sec=timeout_sec)


def spin_until_finished(executor, nodes: Sequence, timeout_sec: float = 0.1,
                        should_stop: Callable[[], bool] | None = None) -> None:
    """spin_once loop (EventsExecutor's spin() is unreliable here) until a node finishes,
    or until ``should_stop()`` is true (checked at least every ``timeout_sec``)."""
    import rclpy
    while rclpy.ok() and not any(getattr(n, 'finished', False) for n in nodes):
        if should_stop is not None and should_stop():
            return
        spin_loop_once(executor, timeout_sec)


#: Signals that end a node's process cleanly (like Ctrl-C): SIGINT, SIGTERM, SIGHUP.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def catch_stop_signals() -> list[int]:
    """Record SIGINT, SIGTERM and SIGHUP in the returned list instead of dying.

    The spin loop polls the list (:func:`spin_until_finished` ``should_stop``), so a
    signal never interrupts a callback half-way: the node finishes the message at hand,
    its ``close()`` runs (the recorder closes its bag), and the process exits with
    ``128 + signal number``.
    """
    received: list[int] = []

    def handler(signum, frame) -> None:
        received.append(signum)

    for sig in STOP_SIGNALS:
        signal.signal(sig, handler)
    return received


def run_standalone(program: str, node_name: str, factory: Callable[[NodeSetup], Any],
                   argv: Sequence[str] | None = None) -> int:
    """Entry point of a ``vswt-*`` console script: one node in its own process.

    Parameter problems end the process with one line on stderr and exit code 2. SIGINT,
    SIGTERM and SIGHUP end it cleanly (:func:`catch_stop_signals`; nodes release resources
    in ``close()``): with the node's own exit code if the run had ended for it, else with
    ``128 + signal number``, after calling the node's ``interrupted(signum)`` if it has one
    (the clock reports where the run stopped).
    """
    argv = list(sys.argv if argv is None else argv)
    received = catch_stop_signals()
    try:
        setup = NodeSetup(node_name, load_parameter_sources(argv))
    except ConfigError as exc:
        print(f'{program}: {exc}', file=sys.stderr)
        return 2
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:   # rcl's own argument/params-file errors
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f'{program}: cannot start: {reason}', file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        node = factory(setup)
        executor = make_executor([node])
        spin_until_finished(executor, [node], should_stop=lambda: bool(received))
        code = getattr(node, 'exit_code', 0)
        if received and not getattr(node, 'finished', False):
            interrupted = getattr(node, 'interrupted', None)
            if interrupted is not None:
                interrupted(received[0])
            code = 128 + received[0]
    except ConfigError as exc:
        print(f'{program}: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 128 + (received[0] if received else signal.SIGINT)
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


class StampedInputs:
    """Messages of several inputs, grouped by header stamp (ns), taken when complete."""

    def __init__(self, names: Iterable[str]):
        self.names = tuple(names)
        self._pending: dict[int, dict[str, Any]] = {}

    def put(self, name: str, stamp_ns: int, msg) -> None:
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
        return self._pending.get(stamp_ns, {}).get(name)

    def drop_before(self, stamp_ns: int) -> None:
        for k in [k for k in self._pending if k < stamp_ns]:
            del self._pending[k]

"""Recorder: writes every topic of the graph, as serialized CDR, into a rosbag2 MCAP bag.

Like ``ros2 bag record -a``: it discovers topics (polling the graph), subscribes to each
with the QoS its publishers offer (``raw=True``: bytes are stored as they arrived) and
stores the offered QoS profiles and the full message definitions in the bag (see
:mod:`vswt_bag`). Log times are simulation times: the header stamp for types
that begin with one (every vswt message, ``/clock``, ``/rosout``), else the last clock.

In lockstep it also proves completeness: every node lists, in its step acknowledgement,
how many messages it published on which topic; the recorder acknowledges step ``k`` on
``/vswt/recorder_ack`` only once it holds all of them, and the clock never lets it fall
more than ``recorder_window`` steps behind. The bag is closed cleanly on SIGINT/SIGTERM,
and its chunks are flushed every simulated second so a killed recorder loses at most that.

A bag that cannot be written mid-run (disk full, file size limit: any ``OSError`` of the
writer) is a recorder fault: the writer finalises the bag at its last complete chunk (see
:class:`vswt_bag.BagWriteError`), the recorder sends a FAULT on
``/vswt/recorder_ack`` whose text names the file, the cause and its errno, and the clock
stops the run with that line (exit code 3). Messages arriving after the fault are dropped;
the recorder process exits with code 6 when the run ends.
"""

import os
import struct
import sys

from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

import vswt_bag as bag
from vswt_common import topics
from vswt_common.lockstep import NodeSetup, ns_to_stamp, period_to_ns, watch_run_end
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import StepAck

#: Types whose CDR payload starts with a builtin_interfaces/Time (possibly in a Header).
STAMPED_PREFIXES = ('vswt_interfaces/', 'rosgraph_msgs/msg/Clock', 'rcl_interfaces/msg/Log',
                    'rcl_interfaces/msg/ParameterEvent', 'std_msgs/msg/Header')

FLUSH_EVERY_NS = 1_000_000_000


def leading_stamp_ns(data: bytes):
    """Sim time at the start of a CDR payload (encapsulation, then int32 sec, uint32 ns)."""
    if len(data) < 12:
        return None
    little = data[1] in (1, 3)
    sec, nsec = struct.unpack_from('<iI' if little else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


class _Ack:
    """The fields of a StepAck the recorder reads (see :func:`parse_step_ack`)."""

    __slots__ = ('kind', 'step', 'node', 'topics', 'counts')

    def __init__(self, kind, step, node, topics_, counts):
        self.kind, self.step, self.node = kind, step, node
        self.topics, self.counts = topics_, counts


def parse_step_ack(data: bytes):
    """kind, step, node, topics and counts of a serialized StepAck (plain CDR), or None.

    What ``deserialize_message(data, StepAck)`` gives for those fields, without building
    the Python message (a header, a time and two arrays per acknowledgement); any layout
    it does not expect returns None and the caller deserializes the usual way.
    """
    try:
        if data[0] != 0 or data[1] not in (0, 1):
            return None
        e = '<' if data[1] == 1 else '>'
        u32 = struct.Struct(e + 'I').unpack_from
        base = 4
        pos = 8                                  # header.stamp (sec, nanosec)
        n = u32(data, base + pos)[0]             # header.frame_id
        pos += 4 + n
        kind = data[base + pos]
        pos += 1
        pos += -pos % 8
        step = struct.unpack_from(e + 'Q', data, base + pos)[0]
        pos += 8

        def string(pos):
            pos += -pos % 4
            n = u32(data, base + pos)[0]
            if n == 0:
                return '', pos + 4
            text = data[base + pos + 4:base + pos + 3 + n].decode()
            return text, pos + 4 + n

        node, pos = string(pos)
        pos += -pos % 4
        count = u32(data, base + pos)[0]
        pos += 4
        names = []
        for _ in range(count):
            name, pos = string(pos)
            names.append(name)
        pos += -pos % 4
        count = u32(data, base + pos)[0]
        pos += 4
        counts = struct.unpack_from(e + f'{count}I', data, base + pos)
        if base + pos + 4 * count > len(data):
            return None
        return _Ack(kind, step, node, names, counts)
    except (IndexError, struct.error, UnicodeDecodeError):
        return None


class RecorderNode(Node):
    """Raw subscriptions to every topic, written with :class:`vswt_bag.BagWriter`."""

    def __init__(self, setup: NodeSetup, name: str = 'recorder'):
        super().__init__(name)
        v = setup.values
        self.params = v
        for pname, value in v.items():
            self.declare_parameter(pname, value, ignore_override=True)
        self.period_ns = period_to_ns(v['control_period'])
        self.required = list(dict.fromkeys(v['topics']))
        self.exclude = set(v['exclude']) | {topics.RECORDER_ACK}
        self.expected = list(dict.fromkeys(v['expected_nodes']))
        self.finished = False
        self.exit_code = 0
        self.write_error = None    # the BagError that ended the recording, if any
        self.writer = bag.BagWriter(v['bag_dir'], compression=v['compression'])
        prefixes = os.environ.get('AMENT_PREFIX_PATH', sys.prefix)
        self._search = [p for p in prefixes.split(os.pathsep) if p]
        self._subs = {}            # topic -> (subscription, channel)
        self._received = {}        # topic -> messages received
        self._clock_ns = 0
        # completeness bookkeeping
        self._acks = {}            # step -> set(nodes)
        self._declared = {}        # step -> {topic: count}
        self._cumulative = {}      # topic -> declared through self._recorded
        self._recorded = -1
        self._last_flush_ns = 0
        self._started = False
        self._ack_pub = self.create_publisher(StepAck, topics.RECORDER_ACK, topics.step_qos())
        self._recorded_msg = StepAck(kind=StepAck.STEP_DONE, node=self.get_name())
        self._ready_pub = self.create_publisher(StepAck, topics.READY, topics.ready_qos())
        watch_run_end(self)
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._discover()
        self.create_timer(0.1, self._discover, clock=steady)
        self._ready_timer = self.create_timer(0.2, self._announce_ready, clock=steady)

    # -- discovery ------------------------------------------------------------------------
    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self.exclude:
                continue
            if not self.params['all_topics'] and topic not in self.required:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic, type_name, infos) -> None:
        offered = [i.qos_profile for i in infos]
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        transient = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
                         else DurabilityPolicy.VOLATILE)
        msg_type = _import_type(type_name)
        definition = bag.message_definition(type_name, self._search)
        type_hash = ''
        try:
            type_hash = str(infos[0].topic_type_hash)
            if not type_hash.startswith('RIHS'):
                type_hash = ''
        except AttributeError:
            pass
        offered_yaml = bag.qos_profiles_yaml([bag.qos_profile_from_rclpy(q) for q in offered])
        channel = self.writer.add_topic(topic, type_name, definition, offered_yaml,
                                        type_description_hash=type_hash)
        stamped = type_name.startswith(STAMPED_PREFIXES)
        is_ack = topic == topics.STEP_ACK
        is_clock = topic == topics.CLOCK
        self._received[topic] = 0

        def on_message(data: bytes) -> None:
            if self.write_error is not None:
                return             # the bag is finalised; the clock is stopping the run
            stamp = leading_stamp_ns(data) if stamped else None
            if is_clock and stamp is not None:
                self._clock_ns = stamp
            log_ns = self._clock_ns if stamp is None else stamp
            try:
                self.writer.write(channel, log_ns, data, publish_time_ns=log_ns)
            except bag.BagWriteError as exc:   # disk full, file size limit, I/O error
                self._write_failed(exc)
                return
            except Exception as exc:   # any other refusal of the writer: stop the run, say why
                self._write_failed(exc, f'cannot record {topic}: {exc}')
                return
            self._received[topic] += 1
            if is_ack:
                self._on_ack(parse_step_ack(data) or deserialize_message(data, StepAck))
            else:
                # a message may be the last missing piece of a step whose acknowledgements
                # came first (a late match delivers the history afterwards)
                self._check_complete()

        sub = self.create_subscription(msg_type, topic, on_message, qos, raw=True)
        self._subs[topic] = (sub, channel)

    # -- readiness and completeness -------------------------------------------------------
    def _announce_ready(self) -> None:
        if self._started:
            self._ready_timer.cancel()
            return
        if all(t in self._subs and self._subs[t][0].get_publisher_count() > 0
               for t in self.required):
            msg = StepAck()
            msg.kind = StepAck.READY
            msg.node = self.get_name()
            self._ready_pub.publish(msg)

    def _on_ack(self, ack) -> None:
        if ack.kind == StepAck.FAULT:
            # the fault is in the bag now: tell the clock it may stop the run
            confirm = StepAck()
            confirm.kind = StepAck.FAULT
            confirm.node = ack.node
            confirm.step = ack.step
            confirm.error = 'recorded'
            self._ack_pub.publish(confirm)
            return
        if ack.kind != StepAck.STEP_DONE:
            return
        self._started = True
        step = int(ack.step)
        self._acks.setdefault(step, set()).add(ack.node)
        declared = self._declared.setdefault(step, {})
        for topic, count in zip(ack.topics, ack.counts):
            if topic not in self.exclude:
                declared[topic] = declared.get(topic, 0) + int(count)
        self._check_complete()

    def _check_complete(self) -> None:
        progressed = False
        while True:
            step = self._recorded + 1
            acks = self._acks.get(step)
            if acks is None or any(n not in acks for n in self.expected):
                break
            if self._received.get(topics.CLOCK, 0) < step + 1:
                break
            # topics not declared in this step were complete through the last one already
            declared = self._declared.get(step, {})
            cumulative = self._cumulative
            received = self._received
            if any(received.get(t, 0) < cumulative.get(t, 0) + c for t, c in declared.items()):
                break
            for topic, count in declared.items():
                cumulative[topic] = cumulative.get(topic, 0) + count
            self._acks.pop(step, None)
            self._declared.pop(step, None)
            self._recorded = step
            progressed = True
        if progressed:
            stamp_ns = self._recorded * self.period_ns
            if stamp_ns - self._last_flush_ns >= FLUSH_EVERY_NS:
                try:
                    self.writer.flush()
                except bag.BagError as exc:
                    self._write_failed(exc)
                    return
                self._last_flush_ns = stamp_ns
            msg = self._recorded_msg
            msg.step = self._recorded
            ns_to_stamp(stamp_ns, msg.header.stamp)
            self._ack_pub.publish(msg)

    def _write_failed(self, exc: Exception, reason: str | None = None) -> None:
        """End the recording after the writer refused a message or a flush.

        Parameters
        ----------
        exc : Exception
            The writer's error (a :class:`vswt_bag.BagWriteError` for a failed
            write: the bag is finalised already).
        reason : str, optional
            The fault text; by default the error's own one-line message.
        """
        if self.write_error is not None:
            return
        self.write_error = exc
        self._fail(reason or str(exc))

    def _fail(self, reason: str) -> None:
        """Report a recorder FAULT (one line on stderr and on ``/vswt/recorder_ack``).

        Parameters
        ----------
        reason : str
            One line: the problem and the fix.
        """
        if self.finished:
            return
        print(f'vswt-recorder: {reason}', file=sys.stderr, flush=True)
        msg = StepAck()
        msg.kind = StepAck.FAULT
        msg.node = self.get_name()
        msg.step = max(self._clock_ns // self.period_ns, 0)   # the step being recorded
        msg.error = reason
        ns_to_stamp(self._clock_ns, msg.header.stamp)
        self._ack_pub.publish(msg)
        self.exit_code = 6

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (idempotent).

        A bag that cannot be finished (disk full at the end) is finalised as far as
        possible by the writer; the reason is printed as one line on stderr.
        """
        if self.writer is not None:
            writer, self.writer = self.writer, None
            try:
                writer.close()
            except bag.BagError as exc:
                print(f'vswt-recorder: {exc}', file=sys.stderr, flush=True)
                self.exit_code = 6


def _import_type(type_name: str):
    pkg, kind, name = type_name.split('/')
    module = __import__(f'{pkg}.{kind}', fromlist=[name])
    return getattr(module, name)


def main(argv=None):
    """Run the ``vswt-recorder`` console script."""
    raise SystemExit(run_standalone('vswt-recorder', 'recorder', RecorderNode, argv))


if __name__ == '__main__':
    main()

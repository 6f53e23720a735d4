"""Recorder: writes every topic of the graph, as serialized CDR, into a rosbag2 MCAP bag.

Like ``ros2 bag record -a``: it discovers topics (polling the graph), subscribes to each
with the QoS its publishers offer (``raw=True``: bytes are stored as they arrived) and
stores the offered QoS profiles and the full message definitions in the bag (see
:mod:`vswt_bag`). Log times are simulation times: the header stamp for types
that begin with one (every vswt message, ``/clock``, ``/rosout``), else the last clock.

In lockstep it also proves completeness: it knows the step topics expected (from the
graph and the scenario, each every step or every N steps) and counts them by header stamp,
dropping a stamp it already holds (the clock re-offers start-up steps). Step ``k`` is
recorded when every step topic has its message of ``t_k``; the recorder says so on
``/vswt/recorder_ack`` every ``ack_every`` steps and at the last one (``StepAck.step`` =
steps recorded), sends a status with the steps held per topic twice a second (the clock
names the publishers of a missing topic from it), and the clock never lets it fall more
than ``recorder_window`` steps behind. A FAULT on ``/vswt/events`` is confirmed once it is
in the bag. The bag is closed cleanly on SIGINT/SIGTERM, and its chunks are flushed every
simulated second so a killed recorder loses at most that.

A bag that cannot be written mid-run (disk full, file size limit: any ``OSError`` of the
writer) is a recorder fault: the writer finalises the bag at its last complete chunk (see
:class:`vswt_bag.BagWriteError`), the recorder sends a FAULT on
``/vswt/recorder_ack`` whose text names the file, the cause and its errno, and the clock
stops the run with that line (exit code 3). Messages arriving after the fault are dropped;
the recorder process exits with code 6 when the run ends.
"""

import json
import os
import sys
from typing import Any

from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

import vswt_bag as bag
from vswt_common import schemas, topics
from vswt_common.descriptors import declare_all
from vswt_common.lockstep import (
    NodeSetup,
    leading_stamp_ns,
    ns_to_stamp,
    period_to_ns,
    watch_run_end,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import StepAck

from .progress import ProgressFile

#: Types whose CDR payload starts with a builtin_interfaces/Time (possibly in a Header).
STAMPED_PREFIXES = ('vswt_interfaces/', 'rosgraph_msgs/msg/Clock', 'rcl_interfaces/msg/Log',
                    'rcl_interfaces/msg/ParameterEvent', 'std_msgs/msg/Header')

FLUSH_EVERY_NS = 1_000_000_000

#: Steps acknowledged one by one at the start (the clock runs them in strict lockstep).
START_STEPS = 3


class RecorderNode(Node):
    """Raw subscriptions to every topic, written with :class:`vswt_bag.BagWriter`."""

    def __init__(self, setup: NodeSetup, name: str = 'recorder'):
        super().__init__(name)
        v = setup.values
        self.params = v
        declare_all(self, v, schemas.schema_for(setup.node_name))
        self.period_ns = period_to_ns(v['control_period'])
        self.required = list(dict.fromkeys(v['topics']))
        self.exclude = set(v['exclude']) | {topics.RECORDER_ACK}
        self.every: dict[str, int] = {}   # step topic -> expected every N steps
        for entry in v['step_topics']:
            topic, every = topics.step_topic_period(entry, 'recorder.step_topics')
            self.every[topic] = every
        self.ack_every = v['ack_every']
        self.n_steps = v['steps']
        self.finished = False
        self.exit_code = 0
        #: the BagError that ended the recording, if any
        self.write_error: Exception | None = None
        self.writer = bag.BagWriter(v['bag_dir'], compression=v['compression'])
        prefixes = os.environ.get('AMENT_PREFIX_PATH', sys.prefix)
        self._search = [p for p in prefixes.split(os.pathsep) if p]
        self._subs: dict[str, tuple[Any, int]] = {}   # topic -> (subscription, channel)
        self._received: dict[str, int] = {}           # topic -> messages received
        self._clock_ns = 0
        # completeness bookkeeping, by stamp
        self._held = dict.fromkeys(self.every, 0)   # topic -> steps covered from step 0
        #: topic -> steps held beyond that
        self._ahead: dict[str, set[int]] = {t: set() for t in self.every}
        self._complete = 0         # steps every step topic covers
        self._last_flush_ns = 0
        #: the steps held completely, for the launcher's watch on a frozen recorder
        self._progress_file = ProgressFile(v['progress_file'])
        self._progress_file.update(0, force=True)
        self.live = self._start_live(v)
        self._ack_pub = self.create_publisher(StepAck, topics.RECORDER_ACK, topics.event_qos())
        self._recorded_msg = StepAck(kind=StepAck.STEP_DONE, node=self.get_name())
        watch_run_end(self)
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._discover()
        self.create_timer(0.1, self._discover, clock=steady)
        self.create_timer(0.5, self._send_status, clock=steady)
        if self.live is not None:    # what the live view holds back goes out within 0.1 s
            self.create_timer(0.1, self._flush_live, clock=steady)

    def _start_live(self, v):
        """Start the live Foxglove view (``live_port`` >= 0), or return None."""
        if v['live_port'] < 0:
            return None
        from .live import LiveServer
        reference = None
        if v['live_turbine_file']:
            from functools import partial

            from vswt_common.reference import reference_rotor_speed
            from vswt_common.turbine import load_turbine_parameters
            reference = partial(reference_rotor_speed, region=v['region'],
                                params=load_turbine_parameters(v['live_turbine_file']))
        server = LiveServer(port=v['live_port'], rate_hz=v['live_rate'], host=v['live_host'],
                            reference=reference)
        print(f'vswt-recorder: live view on {server.url} (Foxglove: Open connection)',
              file=sys.stderr, flush=True)
        return server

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
        live = self.live
        if live is not None:
            live.advertise(topic, type_name, definition)
        stamped = type_name.startswith(STAMPED_PREFIXES)
        is_clock = topic == topics.CLOCK
        is_event = topic == topics.EVENTS
        every = self.every.get(topic) if stamped else None
        held, ahead = self._held, self._ahead.get(topic, set())
        period = self.period_ns
        self._received[topic] = 0

        def on_message(data: bytes) -> None:
            if self.write_error is not None:
                return             # the bag is finalised; the clock is stopping the run
            event = None
            if is_event:
                event = deserialize_message(data, StepAck)
                if event.kind != StepAck.FAULT:
                    return         # a node's word that its last step is done: not recorded
            stamp = leading_stamp_ns(data) if stamped else None
            if is_clock and stamp is not None:
                self._clock_ns = stamp
            step = None
            if every is not None and stamp is not None and stamp % period == 0:
                step = stamp // period
                if step % every:
                    step = None                    # not one of the topic's steps
                elif step < held[topic] or step in ahead:
                    return                         # a repeat (a re-offered start-up step)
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
            if live is not None:                   # decimated; never blocks on a client
                live.offer(topic, log_ns, data)
                if is_clock:
                    live.broadcast_time(log_ns)
            if step is not None and every is not None:
                if step == held[topic]:
                    covered = step + every
                    while covered in ahead:
                        ahead.discard(covered)
                        covered += every
                    held[topic] = covered
                    self._check_complete()
                else:
                    ahead.add(step)
            elif event is not None:
                self._on_event(event)

        sub = self.create_subscription(msg_type, topic, on_message, qos, raw=True)
        self._subs[topic] = (sub, channel)

    # -- completeness -----------------------------------------------------------------
    def _on_event(self, event) -> None:
        if event.kind == StepAck.FAULT:
            # what the bag holds completely first (the clock names the last step from it,
            # in order on the same topic), then: the fault is in the bag, stop the run
            self._send_status()
            confirm = StepAck()
            confirm.kind = StepAck.FAULT
            confirm.node = event.node
            confirm.step = event.step
            confirm.error = 'recorded'
            self._ack_pub.publish(confirm)

    def _check_complete(self) -> None:
        complete = min(self._held.values()) if self._held else 0
        if complete <= self._complete:
            return
        self._complete = complete
        stamp_ns = (complete - 1) * self.period_ns
        if stamp_ns - self._last_flush_ns >= FLUSH_EVERY_NS:
            try:
                self.writer.flush()
            except bag.BagError as exc:
                self._write_failed(exc)
                return
            self._last_flush_ns = stamp_ns
        if complete % self.ack_every == 0 or not self.n_steps or complete >= self.n_steps \
                or complete <= START_STEPS:
            msg = self._recorded_msg
            msg.step = complete
            ns_to_stamp(stamp_ns, msg.header.stamp)
            self._ack_pub.publish(msg)

    def _send_status(self) -> None:
        """Publish the steps recorded and, per step topic, the steps it covers (2 Hz)."""
        self._progress_file.update(self._complete)
        if self.write_error is not None or self.finished:
            return
        msg = StepAck(kind=StepAck.STEP_DONE, node=self.get_name())
        msg.step = self._complete
        msg.topics = list(self._held)
        msg.counts = [min(int(v), 2**32 - 1) for v in self._held.values()]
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

    def _flush_live(self) -> None:
        if self.live is not None:
            self.live.flush()

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (idempotent).

        A bag that cannot be finished (disk full at the end) is finalised as far as
        possible by the writer; the reason is printed as one line on stderr.
        """
        if self.live is not None:
            live, self.live = self.live, None
            live.close()
            path = self.params['live_stats_file']
            if path:
                try:
                    with open(path, 'w', encoding='utf-8') as f:
                        json.dump(live.stats(), f)
                except OSError as exc:
                    print(f'vswt-recorder: cannot write {path}: {exc.strerror}',
                          file=sys.stderr, flush=True)
        try:
            self.writer.close()        # idempotent: a second call does nothing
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

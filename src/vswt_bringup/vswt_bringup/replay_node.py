"""The rclpy side of ``vswt replay``: a player node that republishes recorded messages.

:class:`Player` publishes the serialized messages of a bag, step by step (one step = the
messages of one log time, in recorded order), on their topics with the QoS their
publishers offered when recorded. It is paced by sim time at a rate, or, in lockstep, it
takes the part of the clock and of the upstream nodes (:mod:`vswt_common.lockstep`): it
waits until the expected nodes are in the ROS graph and matched, publishes ``/clock`` and
the recorded inputs of step ``k``, and starts step ``k + 1`` only when every output topic
of the expected nodes has its message of ``t_k`` (the data is the acknowledgement) and the
recorder, if any, is within its window. A start-up step that makes no progress is
published again (``REOFFER_S``), as the clock does.

rclpy is initialised by the caller (:mod:`vswt_bringup.replay`), without rclpy's signal
handlers: SIGINT, SIGTERM and SIGHUP are a KeyboardInterrupt (``children.Stopped``),
handled there.
"""

from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosgraph_msgs.msg import Clock

import vswt_bag as bagmod
from vswt_common import topics
from vswt_common.executor import make_executor
from vswt_common.exit_codes import ExitCode, stopped_by
from vswt_common.lockstep import leading_stamp_ns, ns_to_stamp

NODE_NAME = 'replay'
#: Depth of the replay publishers' history (rosbag2 uses 10): a paced replay into a slow
#: subscriber, and a late-joining transient-local one, lose nothing within it.
HISTORY_DEPTH = topics.STEP_HISTORY_DEPTH
EXIT_OK, EXIT_FAULT, EXIT_STEP_TIMEOUT, EXIT_DISCOVERY_TIMEOUT = (
    ExitCode.OK, ExitCode.FAULT, ExitCode.STEP_TIMEOUT, ExitCode.DISCOVERY_TIMEOUT)
EXIT_INTERRUPTED = stopped_by(signal.SIGINT)
#: Wall seconds without progress at steps 0-1 after which the player publishes them again.
REOFFER_S = 1.0
#: Topics of a node that are not its step outputs.
NOT_OUTPUTS = ('/rosout', '/parameter_events', '/vswt/')

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT,
                'system_default': ReliabilityPolicy.SYSTEM_DEFAULT,
                'best_available': ReliabilityPolicy.BEST_AVAILABLE}
_DURABILITY = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
               'volatile': DurabilityPolicy.VOLATILE,
               'system_default': DurabilityPolicy.SYSTEM_DEFAULT,
               'best_available': DurabilityPolicy.BEST_AVAILABLE}
_LIVELINESS = {'automatic': LivelinessPolicy.AUTOMATIC,
               'manual_by_topic': LivelinessPolicy.MANUAL_BY_TOPIC,
               'system_default': LivelinessPolicy.SYSTEM_DEFAULT,
               'best_available': LivelinessPolicy.BEST_AVAILABLE}


def _finite(ns: int) -> bool:
    return 0 < ns < bagmod.DURATION_INFINITE_NS


def publisher_qos(offers: Sequence['bagmod.QosProfile']) -> QoSProfile:
    """Return the QoS to republish with, adapted from the recorded offers as rosbag2 does.

    If every offer agrees on the policies that decide compatibility (reliability,
    durability, deadline, liveliness and its lease), that profile is offered again;
    otherwise rosbag2's default (reliable, volatile). History is keep-last
    :data:`HISTORY_DEPTH` (the recorded offers say "unknown": DDS does not announce it),
    or keep-all when recorded so. Infinite or unset durations stay unset.
    """
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    if not offers:
        return qos
    first = offers[0]
    key = (first.reliability, first.durability, first.deadline, first.liveliness,
           first.liveliness_lease_duration)
    if any((o.reliability, o.durability, o.deadline, o.liveliness,
            o.liveliness_lease_duration) != key for o in offers[1:]):
        return qos
    if first.history == 'keep_all':
        qos.history = HistoryPolicy.KEEP_ALL
    elif first.history == 'keep_last' and first.depth > 0:
        qos.depth = max(first.depth, HISTORY_DEPTH)
    qos.reliability = _RELIABILITY.get(first.reliability, ReliabilityPolicy.RELIABLE)
    qos.durability = _DURABILITY.get(first.durability, DurabilityPolicy.VOLATILE)
    if first.liveliness in _LIVELINESS:
        qos.liveliness = _LIVELINESS[first.liveliness]
    if _finite(first.liveliness_lease_duration):
        qos.liveliness_lease_duration = Duration(nanoseconds=first.liveliness_lease_duration)
    if _finite(first.deadline):
        qos.deadline = Duration(nanoseconds=first.deadline)
    if _finite(first.lifespan):
        qos.lifespan = Duration(nanoseconds=first.lifespan)
    return qos


def import_type(type_name: str):
    """``pkg/msg/Type`` -> the installed Python message class (ImportError if absent)."""
    pkg, kind, name = type_name.split('/')
    module = __import__(f'{pkg}.{kind}', fromlist=[name])
    return getattr(module, name)


@dataclass
class PlayResult:
    """Outcome of a playback: exit code, message, steps and messages played, times."""

    exit_code: int = EXIT_OK
    message: str = ''
    steps: int = 0
    messages: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    wall_time: float = 0.0          # from the first published step to the end
    per_topic: dict = field(default_factory=dict)


class StopPlayback(Exception):
    """Raised to end a playback with an exit code and a message."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


class Player:
    """Publishers for the planned topics, pacing, and (optionally) the lockstep handshake.

    Parameters
    ----------
    topic_types, topic_offers : dict
        topic -> type name, topic -> recorded QoS offers (:class:`bag.QosProfile` list).
    clock : None, 'stamps' or 'hz'
        Publish ``/clock``: at every recorded stamp, or at ``clock_hz`` (player time).
    rate : float
        Sim seconds per wall second; 0: no pacing (each step waits for the DDS
        acknowledgements of its reliable samples, or for the lockstep acks).
    expect : list of node names
        Lockstep: nodes the player waits for (in the ROS graph) and steps.
    expect_topics : list of topics
        Their step outputs, whose message of ``t_k`` ends step ``k``; default: what the
        expected nodes publish, found in the ROS graph.
    recorder : str
        Node name of a recorder whose ``/vswt/recorder_ack`` is waited for ('' for none).
    period_ns : int
        Step of the recorded grid (step index = log time // period).
    watch : callable returning an error text or None
        Polled while waiting (e.g. "a child process died").
    """

    def __init__(self, topic_types: dict, topic_offers: dict, *, clock=None, clock_hz=0.0,
                 clock_offers=(), rate=1.0, expect: Sequence[str] = (),
                 expect_topics: Sequence[str] = (), recorder: str = '',
                 period_ns: int | None = None, step_timeout=10.0, discovery_timeout=60.0,
                 recorder_window=10, wait_for_subscribers=False, progress=True,
                 span_ns: tuple[int, int] = (0, 0), watch: Callable[[], str | None] | None = None,
                 live=None):
        self.node = rclpy.create_node(NODE_NAME)
        self.rate = float(rate)
        self.clock_mode = clock
        self.clock_hz = float(clock_hz)
        self.expect = list(dict.fromkeys(expect))
        self._explicit_outputs = list(expect_topics)
        self.recorder = recorder
        self.handshake = bool(self.expect or self.recorder)
        self.period_ns = period_ns
        self.step_timeout = step_timeout
        self.discovery_timeout = discovery_timeout
        self.window = recorder_window
        self.wait_for_subscribers = wait_for_subscribers
        self.progress_enabled = progress
        self.span_ns = span_ns
        self.watch = watch
        self.live = live             # a vswt_bringup.live.LiveServer, or None
        self._tty = sys.stderr.isatty()
        self._last_progress = 0.0
        self._t_start: float | None = None
        self.pubs = {}
        self.reliable = {}
        for topic, type_name in topic_types.items():
            qos = publisher_qos(topic_offers.get(topic, []))
            self.pubs[topic] = self.node.create_publisher(import_type(type_name), topic, qos)
            self.reliable[topic] = qos.reliability == ReliabilityPolicy.RELIABLE
        self.clock_pub = None
        if clock:
            qos = publisher_qos(list(clock_offers)) if clock_offers else topics.step_qos()
            self.clock_pub = self.node.create_publisher(Clock, topics.CLOCK, qos)
            self.reliable[topics.CLOCK] = qos.reliability == ReliabilityPolicy.RELIABLE
        self._clock_msg = Clock()
        self._outs: dict[str, int] = {}      # expected output topic -> latest stamp
        self._early: dict[int, list] = {}   # start-up steps, kept to publish again
        self._faults: list[str] = []
        self._recorded = -1
        self._nodes_done = -1        # last step every expected node has acknowledged
        self._end_pub = None
        self._subs = []
        if self.handshake:
            from vswt_interfaces.msg import StepAck
            self._StepAck = StepAck
            self._end_pub = self.node.create_publisher(StepAck, topics.RUN_END,
                                                       topics.event_qos())
            self._subs.append(self.node.create_subscription(
                StepAck, topics.EVENTS, self._on_event, topics.event_qos()))
            if self.recorder:
                self._recorder_sub = self.node.create_subscription(
                    StepAck, topics.RECORDER_ACK, self._on_recorder, topics.event_qos())
                self._subs.append(self._recorder_sub)
        self.executor = make_executor([self.node])

    # -- handshake callbacks ----------------------------------------------------------------
    def _watch_output(self, topic: str, type_name: str) -> None:
        """Subscribe (raw, volatile) to an expected node's output; keep its latest stamp."""
        if topic in self._outs:
            return
        self._outs[topic] = -1

        def on_output(data: bytes) -> None:
            ns = leading_stamp_ns(data)
            if ns is not None:
                if ns > self._outs[topic]:
                    self._outs[topic] = ns

        self._subs.append(self.node.create_subscription(
            import_type(type_name), topic, on_output, topics.input_qos(), raw=True))

    def _resolve_outputs(self) -> list[str]:
        """Return the expected nodes not in the graph; watch what the others publish."""
        missing = []
        names = {n for n, _ns in self.node.get_node_names_and_namespaces()}
        for node in self.expect:
            if node not in names:
                missing.append(node)
                continue
            if self._explicit_outputs:
                continue
            for topic, types in self.node.get_publisher_names_and_types_by_node(node, '/'):
                if not topic.startswith(NOT_OUTPUTS):
                    self._watch_output(topic, types[0])
        if self._explicit_outputs:
            known = dict(self.node.get_topic_names_and_types())
            for topic in self._explicit_outputs:
                if topic in known:
                    self._watch_output(topic, known[topic][0])
                elif topic not in self._outs:
                    missing.append(f'a publisher of {topic}')
        return missing

    def _on_event(self, msg) -> None:
        if msg.kind == self._StepAck.FAULT:
            self._faults.append(f'{msg.node} stopped the replay at step {msg.step}: {msg.error}')

    def _on_recorder(self, msg) -> None:
        if msg.kind == self._StepAck.FAULT:
            self._faults.append(f'recorder failed at step {msg.step}: {msg.error}')
        else:
            self._recorded = max(self._recorded, int(msg.step) - 1)

    # -- waiting ----------------------------------------------------------------------------
    def _spin(self, timeout: float) -> None:
        if self._subs:
            self.executor.spin_once(timeout_sec=max(timeout, 0.0))
        elif timeout > 0:
            time.sleep(timeout)

    def _check(self) -> None:
        if self._faults:
            raise StopPlayback(EXIT_FAULT, self._faults[0])
        if self.watch is not None:
            problem = self.watch()
            if problem:
                raise StopPlayback(EXIT_FAULT, problem)

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.discovery_timeout
        while True:
            self._check()
            missing = self._resolve_outputs() if self.handshake else []
            if not missing and self.handshake:
                missing += [f'a publisher of {t}' for t, sub in self._out_subs()
                            if sub.get_publisher_count() == 0]
                if self.recorder and self._recorder_sub.get_publisher_count() == 0:
                    missing.append(self.recorder)
                missing += [f'the subscribers of {t}' for t in self._inputs_of_expected()
                            if self.pubs[t].get_subscription_count() == 0]
                if self.expect and not self._outs:
                    missing.append('their outputs')
            unmatched = [t for t, p in self.pubs.items() if p.get_subscription_count() == 0] \
                if self.wait_for_subscribers else []
            if self.wait_for_subscribers and self.clock_pub is not None \
                    and self.clock_pub.get_subscription_count() == 0:
                unmatched.append(topics.CLOCK)
            if not missing and not unmatched:
                return
            if time.monotonic() > deadline:
                what = []
                if missing:
                    what.append(f'{", ".join(repr(n) for n in missing)} not ready')
                if unmatched:
                    what.append(f'no subscriber on {", ".join(unmatched)}')
                raise StopPlayback(EXIT_DISCOVERY_TIMEOUT,
                                   f'{" and ".join(what)} within {self.discovery_timeout:g} s; '
                                   f'check that they run on ROS_DOMAIN_ID {_domain()}')
            self._spin(0.05)

    def _out_subs(self):
        return [(s.topic_name, s) for s in self._subs if s.topic_name in self._outs]

    def _inputs_of_expected(self) -> list[str]:
        """Return the replayed topics some expected node subscribes to."""
        wanted = set()
        names = {n for n, _ns in self.node.get_node_names_and_namespaces()}
        for node in self.expect:
            if node in names:
                wanted.update(t for t, _ty in
                              self.node.get_subscriber_names_and_types_by_node(node, '/'))
        return [t for t in self.pubs if t in wanted]

    def _wait_step(self, step: int, last: bool) -> None:
        t0 = t_moved = time.monotonic()
        stamp = step * (self.period_ns or 0)
        while True:
            self._check()
            late = [t for t, ns in self._outs.items() if ns < stamp]
            nodes_done = step <= self._nodes_done or not late
            need_rec = step if last else step + 1 - self.window
            rec_done = not self.recorder or self._recorded >= need_rec
            if nodes_done:
                self._nodes_done = max(self._nodes_done, step)
            if nodes_done and rec_done:
                return
            now = time.monotonic()
            if step in self._early and now - t_moved > REOFFER_S:
                for k in sorted(self._early):         # a start-up sample lost: again
                    for pub, data in self._early[k]:
                        pub.publish(data)
                t_moved = now
            if now - t0 > self.step_timeout:
                t = step * (self.period_ns or 0) * 1e-9
                if not nodes_done:
                    who = sorted({i.node_name for topic in late for i in
                                  self.node.get_publishers_info_by_topic(topic)} or
                                 set(self.expect))
                    what = f'node(s) {", ".join(repr(n) for n in who)} did not finish'
                else:
                    what = f'recorder {self.recorder!r} did not record'
                    step = max(need_rec, 0)
                raise StopPlayback(EXIT_STEP_TIMEOUT,
                                   f'{what} step {step} (t = {t:.3f} s) within '
                                   f'{self.step_timeout:g} s')
            self._spin(0.05)

    def _wait_acked(self, used: Iterable[str]) -> None:
        timeout = Duration(seconds=self.step_timeout)
        for topic in used:
            if not self.reliable.get(topic):
                continue
            pub = self.clock_pub if topic == topics.CLOCK else self.pubs[topic]
            if not pub.wait_for_all_acked(timeout):
                raise StopPlayback(EXIT_STEP_TIMEOUT,
                                   f'the subscribers of {topic} did not acknowledge within '
                                   f'{self.step_timeout:g} s')

    # -- output -------------------------------------------------------------------------------
    def _publish_clock(self, ns: int) -> None:
        ns_to_stamp(ns, self._clock_msg.clock)
        self.clock_pub.publish(self._clock_msg)

    def _progress(self, t_ns: int, steps: int, force: bool = False) -> None:
        if not self.progress_enabled or self._t_start is None:
            return
        now = time.monotonic()
        if not force and now - self._last_progress < (0.25 if self._tty else 10.0):
            return
        self._last_progress = now
        lo, hi = self.span_ns
        span = max(hi - lo, 1)
        frac = min(max((t_ns - lo) / span, 0.0), 1.0)
        elapsed = max(now - self._t_start, 1e-9)
        bar = '#' * int(30 * frac) + '-' * (30 - int(30 * frac))
        line = (f'[{bar}] {t_ns * 1e-9:8.2f}/{hi * 1e-9:.2f} s sim  '
                f'{steps / elapsed:7.0f} steps/s')
        sys.stderr.write(('\r' + line + ('\n' if force else '')) if self._tty else line + '\n')
        sys.stderr.flush()

    def end_progress_line(self) -> None:
        """End the progress line on a terminal."""
        if self.progress_enabled and self._tty:
            sys.stderr.write('\n')
            sys.stderr.flush()

    # -- the loop -------------------------------------------------------------------------------
    def play(self, groups: Callable[[], Iterator[tuple[int, list]]], *, loop=False,
             delay=0.0) -> PlayResult:
        """Publish every group ``(log_ns, [(topic, cdr_bytes), ...])`` of ``groups()``."""
        result = PlayResult()
        try:
            self._wait_ready()
            while True:
                if delay > 0:
                    end = time.monotonic() + delay
                    while time.monotonic() < end:
                        self._spin(min(0.05, end - time.monotonic()))
                self._play_once(groups(), result)
                if not loop:
                    break
            if self._t_start is not None:
                result.wall_time = time.monotonic() - self._t_start
            if result.last_ns is not None:
                self._progress(result.last_ns, result.steps, force=True)
        except StopPlayback as stop:
            result.exit_code, result.message = stop.code, stop.message
            if self._t_start is not None:
                result.wall_time = time.monotonic() - self._t_start
            self.end_progress_line()
        except KeyboardInterrupt as exc:   # vswt_bringup.children.Stopped names the signal
            if self._t_start is not None:
                result.wall_time = time.monotonic() - self._t_start
            self.end_progress_line()
            at = f' at t = {result.last_ns * 1e-9:.3f} s' if result.last_ns is not None else ''
            result.exit_code = getattr(exc, 'exit_code', EXIT_INTERRUPTED)
            result.message = (f'stopped by {exc}{at}' if getattr(exc, 'signum', None)
                              else f'interrupted{at}')
        return result

    def _play_once(self, groups: Iterator[tuple[int, list]], result: PlayResult) -> None:
        wall0 = None
        sim0 = None
        next_tick = None
        tick = 1.0 / self.clock_hz if self.clock_mode == 'hz' and self.clock_hz > 0 else None
        for log_ns, msgs in groups:
            if wall0 is None:
                wall0, sim0 = time.monotonic(), log_ns
                if self._t_start is None:
                    self._t_start = wall0
                next_tick = wall0 if tick else None
            if self.rate > 0:
                target = wall0 + (log_ns - sim0) * 1e-9 / self.rate
                while True:
                    now = time.monotonic()
                    if tick and next_tick <= min(now, target):
                        self._publish_clock(sim0 + int((next_tick - wall0) * self.rate * 1e9))
                        next_tick += tick
                        continue
                    if now >= target:
                        break
                    wake = min(target, next_tick) if tick else target
                    self._spin(min(wake - now, 0.05))
                    self._check()
                    self._progress(result.last_ns if result.last_ns is not None else log_ns,
                                   result.steps)
            used = []
            if self.clock_mode == 'stamps':
                self._publish_clock(log_ns)
                used.append(topics.CLOCK)
            counts: dict[str, int] = {topics.CLOCK: 1} if self.clock_mode == 'stamps' else {}
            live = self.live
            for topic, data in msgs:
                self.pubs[topic].publish(data)
                if live is not None:
                    live.offer(topic, log_ns, data)
            if live is not None:
                live.broadcast_time(log_ns)
                counts[topic] = counts.get(topic, 0) + 1
                result.per_topic[topic] = result.per_topic.get(topic, 0) + 1
            used.extend(t for t in counts if t != topics.CLOCK)
            result.messages += len(msgs)
            result.steps += 1
            if result.first_ns is None:
                result.first_ns = log_ns
            result.last_ns = log_ns
            if self.handshake:
                step = log_ns // self.period_ns
                if step < 2:
                    sent = [(self.pubs[t], d) for t, d in msgs]
                    if self.clock_mode == 'stamps':
                        clock = Clock()
                        ns_to_stamp(log_ns, clock.clock)
                        sent.insert(0, (self.clock_pub, clock))
                    self._early[step] = sent
                else:
                    self._early.clear()
                self._wait_step(step, last=False)
            elif self.rate == 0:
                self._wait_acked(used)
            self._progress(log_ns, result.steps)
        if self.handshake and result.last_ns is not None:
            self._wait_step(result.last_ns // self.period_ns, last=True)

    def end_run(self) -> None:
        """Tell the lockstep nodes the run is over (``/vswt/run_end``), as the clock does."""
        pub = self._end_pub
        if pub is None:
            return
        try:
            end = self._StepAck()
            end.kind = self._StepAck.RUN_END
            end.node = NODE_NAME
            end.step = max(self._nodes_done, 0)
            pub.publish(end)
            pub.wait_for_all_acked(Duration(seconds=2.0))
        except Exception:  # noqa: BLE001 - context shut down (Ctrl-C): nothing to deliver
            pass

    def close(self) -> None:
        """Wait up to 3 s for the last samples to be acknowledged, then close."""
        # let the last samples reach their subscribers before the writers go away
        # (a reliable sample still in flight is lost with its writer)
        deadline = time.monotonic() + 3.0
        for pub in [self.clock_pub, *self.pubs.values()]:
            left = deadline - time.monotonic()
            if pub is None or left <= 0:
                continue
            try:
                pub.wait_for_all_acked(Duration(seconds=left))
            except Exception:  # noqa: BLE001 - context shut down (Ctrl-C)
                break
        try:
            self.executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass
        self.node.destroy_node()


def _domain() -> str:
    import os
    return os.environ.get('ROS_DOMAIN_ID', '0')

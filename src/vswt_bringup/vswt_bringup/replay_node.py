"""The rclpy side of ``vswt replay``: a player node that republishes recorded messages.

:class:`Player` publishes the serialized messages of a bag, step by step (one step = the
messages of one log time, in recorded order), on their topics with the QoS their
publishers offered when recorded. It is paced by sim time at a rate, or, in lockstep, it
takes the part of the clock and of the upstream nodes of the lockstep handshake
(:mod:`vswt_common.lockstep`): it waits for every expected node's ``/vswt/ready``,
publishes ``/clock`` and the recorded inputs of step ``k`` followed by its own StepAck
(named ``replay``, listing what it published), and starts step ``k + 1`` only when every
expected node has acknowledged ``k`` (and the recorder, if any, is within its window).

rclpy is initialised by the caller (:mod:`vswt_bringup.replay`), without rclpy's signal
handlers: SIGINT, SIGTERM and SIGHUP are a KeyboardInterrupt (``children.Stopped``),
handled there.
"""

from __future__ import annotations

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
from vswt_common.lockstep import ns_to_stamp

NODE_NAME = 'replay'
#: Depth of the replay publishers' history (rosbag2 uses 10): a paced replay into a slow
#: subscriber, and a late-joining transient-local one, lose nothing within it.
HISTORY_DEPTH = topics.STEP_HISTORY_DEPTH
EXIT_OK, EXIT_FAULT, EXIT_STEP_TIMEOUT, EXIT_DISCOVERY_TIMEOUT, EXIT_INTERRUPTED = 0, 3, 4, 5, 130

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
        Lockstep: nodes whose ``/vswt/ready`` and ``/vswt/step_ack`` the player waits for.
    recorder : str
        Node name of a recorder whose ``/vswt/recorder_ack`` is waited for ('' for none).
    period_ns : int
        Step of the recorded grid (step index = log time // period).
    watch : callable returning an error text or None
        Polled while waiting (e.g. "a child process died").
    """

    def __init__(self, topic_types: dict, topic_offers: dict, *, clock=None, clock_hz=0.0,
                 clock_offers=(), rate=1.0, expect: Sequence[str] = (), recorder: str = '',
                 period_ns: int | None = None, step_timeout=10.0, discovery_timeout=60.0,
                 recorder_window=10, wait_for_subscribers=False, progress=True,
                 span_ns: tuple[int, int] = (0, 0), watch: Callable[[], str | None] | None = None):
        self.node = rclpy.create_node(NODE_NAME)
        self.rate = float(rate)
        self.clock_mode = clock
        self.clock_hz = float(clock_hz)
        self.expect = list(dict.fromkeys(expect))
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
        self._ready: set[str] = set()
        self._acks: dict[int, set[str]] = {}
        self._faults: list[str] = []
        self._recorded = -1
        self._nodes_done = -1        # last step every expected node has acknowledged
        self._end_pub = None
        self._subs = []
        if self.handshake:
            from vswt_interfaces.msg import StepAck
            self._StepAck = StepAck
            self._ack_pub = self.node.create_publisher(StepAck, topics.STEP_ACK,
                                                       topics.step_qos())
            if hasattr(StepAck, 'RUN_END') and hasattr(topics, 'RUN_END'):
                self._end_pub = self.node.create_publisher(StepAck, topics.RUN_END,
                                                           topics.step_qos())
            self._subs.append(self.node.create_subscription(
                StepAck, topics.READY, self._on_ready, topics.ready_qos()))
            self._subs.append(self.node.create_subscription(
                StepAck, topics.STEP_ACK, self._on_ack, topics.step_qos()))
            if self.recorder:
                self._subs.append(self.node.create_subscription(
                    StepAck, topics.RECORDER_ACK, self._on_recorder, topics.step_qos()))
        self.executor = make_executor([self.node])

    # -- handshake callbacks ----------------------------------------------------------------
    def _on_ready(self, msg) -> None:
        if msg.kind == self._StepAck.READY:
            self._ready.add(msg.node)

    def _on_ack(self, msg) -> None:
        if msg.node == NODE_NAME:
            return
        if msg.kind == self._StepAck.FAULT:
            self._faults.append(f'{msg.node} stopped the replay at step {msg.step}: {msg.error}')
        elif msg.kind == self._StepAck.STEP_DONE:
            self._acks.setdefault(int(msg.step), set()).add(msg.node)

    def _on_recorder(self, msg) -> None:
        if msg.kind == self._StepAck.FAULT:
            self._faults.append(f'recorder failed at step {msg.step}: {msg.error}')
        else:
            self._recorded = max(self._recorded, int(msg.step))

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
        needed = self.expect + ([self.recorder] if self.recorder else [])
        while True:
            self._check()
            missing = [n for n in needed if n not in self._ready]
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
                    what.append(f'node(s) {", ".join(repr(n) for n in missing)} not ready')
                if unmatched:
                    what.append(f'no subscriber on {", ".join(unmatched)}')
                raise StopPlayback(EXIT_DISCOVERY_TIMEOUT,
                                   f'{" and ".join(what)} within {self.discovery_timeout:g} s; '
                                   f'check that they run on ROS_DOMAIN_ID {_domain()}')
            self._spin(0.05)

    def _wait_step(self, step: int, last: bool) -> None:
        t0 = time.monotonic()
        while True:
            self._check()
            got = self._acks.get(step, set())
            nodes_done = step <= self._nodes_done or all(n in got for n in self.expect)
            need_rec = step if last else step + 1 - self.window
            rec_done = not self.recorder or self._recorded >= need_rec
            if nodes_done:
                self._nodes_done = max(self._nodes_done, step)
                self._acks.pop(step, None)
            if nodes_done and rec_done:
                return
            if time.monotonic() - t0 > self.step_timeout:
                t = step * (self.period_ns or 0) * 1e-9
                if not nodes_done:
                    late = [n for n in self.expect if n not in got]
                    what = f'node(s) {", ".join(repr(n) for n in late)} did not finish'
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
            for topic, data in msgs:
                self.pubs[topic].publish(data)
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
                ack = self._StepAck()
                ns_to_stamp(log_ns, ack.header.stamp)
                ack.kind = self._StepAck.STEP_DONE
                ack.step = step
                ack.node = NODE_NAME
                ack.topics = list(counts)
                ack.counts = list(counts.values())
                self._ack_pub.publish(ack)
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

"""The rclpy side of ``vswt replay``: a player node that republishes recorded messages.

:class:`Player` publishes the serialized messages of a bag, step by step (one step = the
messages of one log time, in recorded order), on their topics with the QoS their
publishers offered when recorded. It is paced by sim time at a rate, or, in lockstep, it
takes the part of the clock and of the upstream nodes (:mod:`vswt_common.lockstep`): it
waits until the expected nodes are in the ROS graph and matched, publishes ``/clock`` and
the recorded inputs of step ``k``, and starts step ``k + 1`` only when every output topic
of the expected nodes has its message of ``t_k`` (the data is the acknowledgement) and the
recorder, if any, is within its window (:mod:`.replay_handshake`). A start-up step that
makes no progress is published again (``REOFFER_S``), as the clock does.

rclpy is initialised by the caller (:mod:`vswt_bringup.replay`), without rclpy's signal
handlers: SIGINT, SIGTERM and SIGHUP are a KeyboardInterrupt (``children.Stopped``),
handled there.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import rclpy
from rclpy.duration import Duration
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from vswt_common import topics
from vswt_common.executor import make_executor
from vswt_common.lockstep import ns_to_stamp

from .progress_bar import ProgressBar
from .replay_handshake import NOT_OUTPUTS, Handshake
from .replay_qos import HISTORY_DEPTH, import_type, publisher_qos
from .replay_result import (
    EXIT_DISCOVERY_TIMEOUT,
    EXIT_FAULT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_STEP_TIMEOUT,
    PlayResult,
    StopPlayback,
)

if TYPE_CHECKING:
    from .live import LiveServer

__all__ = ['EXIT_DISCOVERY_TIMEOUT', 'EXIT_FAULT', 'EXIT_INTERRUPTED', 'EXIT_OK',
           'EXIT_STEP_TIMEOUT', 'HISTORY_DEPTH', 'NODE_NAME', 'NOT_OUTPUTS', 'PlayResult',
           'Player', 'StopPlayback', 'import_type', 'publisher_qos']

NODE_NAME = 'replay'
#: Wall seconds without progress at steps 0-1 after which the player publishes them again.
REOFFER_S = 1.0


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

    def __init__(self, topic_types: dict[str, str], topic_offers: dict[str, list[Any]], *,
                 clock: str | None = None, clock_hz: float = 0.0, clock_offers: Sequence = (),
                 rate: float = 1.0, expect: Sequence[str] = (),
                 expect_topics: Sequence[str] = (), recorder: str = '',
                 period_ns: int | None = None, step_timeout: float = 10.0,
                 discovery_timeout: float = 60.0, recorder_window: int = 10,
                 wait_for_subscribers: bool = False, progress: bool = True,
                 span_ns: tuple[int, int] = (0, 0), watch: Callable[[], str | None] | None = None,
                 live: LiveServer | None = None):
        self.node = rclpy.create_node(NODE_NAME)
        self.rate = float(rate)
        self.clock_mode = clock
        self.clock_hz = float(clock_hz)
        self.expect = list(dict.fromkeys(expect))
        self.recorder = recorder
        self.period_ns = period_ns or 0
        self.step_timeout = step_timeout
        self.discovery_timeout = discovery_timeout
        self.wait_for_subscribers = wait_for_subscribers
        self.span_ns = span_ns
        self.watch = watch
        self.live = live
        self._bar = ProgressBar(progress)
        self._t_start: float | None = None
        self.pubs: dict[str, Publisher] = {}
        self.reliable: dict[str, bool] = {}
        for topic, type_name in topic_types.items():
            qos = publisher_qos(topic_offers.get(topic, []))
            self.pubs[topic] = self.node.create_publisher(import_type(type_name), topic, qos)
            self.reliable[topic] = qos.reliability == ReliabilityPolicy.RELIABLE
        self.clock_pub: Publisher | None = None
        if clock:
            qos = publisher_qos(list(clock_offers)) if clock_offers else topics.step_qos()
            self.clock_pub = self.node.create_publisher(Clock, topics.CLOCK, qos)
            self.reliable[topics.CLOCK] = qos.reliability == ReliabilityPolicy.RELIABLE
        self._clock_msg = Clock()
        #: the lockstep side (expected nodes or a recorder), None for a plain playback
        self.handshake: Handshake | None = None
        if self.expect or self.recorder:
            self.handshake = Handshake(self.node, self.pubs, expect=self.expect,
                                       expect_topics=expect_topics, recorder=recorder,
                                       window=recorder_window)
        self.executor = make_executor([self.node])

    # -- waiting ----------------------------------------------------------------------------
    def _spin(self, timeout: float) -> None:
        if self.handshake is not None:
            self.executor.spin_once(timeout_sec=max(timeout, 0.0))
        elif timeout > 0:
            time.sleep(timeout)

    def _check(self) -> None:
        if self.handshake is not None and self.handshake.faults:
            raise StopPlayback(EXIT_FAULT, self.handshake.faults[0])
        if self.watch is not None:
            problem = self.watch()
            if problem:
                raise StopPlayback(EXIT_FAULT, problem)

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.discovery_timeout
        while True:
            self._check()
            missing = self.handshake.not_ready() if self.handshake is not None else []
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
                domain = os.environ.get('ROS_DOMAIN_ID', '0')
                raise StopPlayback(EXIT_DISCOVERY_TIMEOUT,
                                   f'{" and ".join(what)} within {self.discovery_timeout:g} s; '
                                   f'check that they run on ROS_DOMAIN_ID {domain}')
            self._spin(0.05)

    def _wait_step(self, handshake: Handshake, step: int, last: bool) -> None:
        t0 = t_moved = time.monotonic()
        stamp = step * self.period_ns
        while True:
            self._check()
            nodes_done, recorder_done = handshake.step_done(step, stamp, last)
            if nodes_done and recorder_done:
                return
            now = time.monotonic()
            if step in handshake.early and now - t_moved > REOFFER_S:
                handshake.reoffer()                  # a start-up sample lost: again
                t_moved = now
            if now - t0 > self.step_timeout:
                raise handshake.timeout(step, stamp, last, nodes_done, self.step_timeout)
            self._spin(0.05)

    def _wait_acked(self, used: Iterable[str]) -> None:
        timeout = Duration(seconds=self.step_timeout)
        for topic in used:
            if not self.reliable.get(topic):
                continue
            pub = self.clock_pub if topic == topics.CLOCK else self.pubs[topic]
            if pub is not None and not pub.wait_for_all_acked(timeout):
                raise StopPlayback(EXIT_STEP_TIMEOUT,
                                   f'the subscribers of {topic} did not acknowledge within '
                                   f'{self.step_timeout:g} s')

    # -- output -------------------------------------------------------------------------------
    def _publish_clock(self, ns: int) -> None:
        assert self.clock_pub is not None, 'no /clock publisher (clock mode None)'
        ns_to_stamp(ns, self._clock_msg.clock)
        self.clock_pub.publish(self._clock_msg)

    def _progress(self, t_ns: int, steps: int, force: bool = False) -> None:
        lo, hi = self.span_ns
        self._bar.show((t_ns - lo) / max(hi - lo, 1), t_ns * 1e-9, hi * 1e-9, steps, force)

    def end_progress_line(self) -> None:
        """End the progress line on a terminal."""
        self._bar.end_line()

    # -- the loop -------------------------------------------------------------------------------
    def play(self, groups: Callable[[], Iterator[tuple[int, list[tuple[str, bytes]]]]], *,
             loop: bool = False, delay: float = 0.0) -> PlayResult:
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
            if result.last_ns is not None:
                self._progress(result.last_ns, result.steps, force=True)
        except StopPlayback as stop:
            result.exit_code, result.message = stop.code, stop.message
            self.end_progress_line()
        except KeyboardInterrupt as exc:   # vswt_bringup.children.Stopped names the signal
            self.end_progress_line()
            result.interrupted(exc)
        if self._t_start is not None:
            result.wall_time = time.monotonic() - self._t_start
        return result

    def _pace(self, log_ns: int, wall0: float, sim0: int, result: PlayResult) -> None:
        """Wait until ``log_ns`` is due at the rate, publishing ``/clock`` ticks meanwhile."""
        tick = 1.0 / self.clock_hz if self.clock_mode == 'hz' and self.clock_hz > 0 else None
        target = wall0 + (log_ns - sim0) * 1e-9 / self.rate
        while True:
            now = time.monotonic()
            if tick is not None and self._next_tick <= min(now, target):
                self._publish_clock(sim0 + int((self._next_tick - wall0) * self.rate * 1e9))
                self._next_tick += tick
                continue
            if now >= target:
                break
            wake = min(target, self._next_tick) if tick is not None else target
            self._spin(min(wake - now, 0.05))
            self._check()
            self._progress(result.last_ns if result.last_ns is not None else log_ns,
                           result.steps)

    def _play_once(self, groups: Iterator[tuple[int, list[tuple[str, bytes]]]],
                   result: PlayResult) -> None:
        wall0: float | None = None
        sim0 = 0
        for log_ns, msgs in groups:
            if wall0 is None:
                wall0, sim0 = time.monotonic(), log_ns
                if self._t_start is None:
                    self._t_start = wall0
                    self._bar.start()
                self._next_tick = wall0
            if self.rate > 0:
                self._pace(log_ns, wall0, sim0, result)
            used = []
            if self.clock_mode == 'stamps':
                self._publish_clock(log_ns)
                used.append(topics.CLOCK)
            live = self.live
            for topic, data in msgs:
                self.pubs[topic].publish(data)
                if live is not None:
                    live.offer(topic, log_ns, data)
                result.per_topic[topic] = result.per_topic.get(topic, 0) + 1
            if live is not None:
                live.broadcast_time(log_ns)
            used.extend(dict.fromkeys(topic for topic, _data in msgs))
            result.messages += len(msgs)
            result.steps += 1
            if result.first_ns is None:
                result.first_ns = log_ns
            result.last_ns = log_ns
            if self.handshake is not None:
                step = log_ns // self.period_ns
                sent: list[tuple[Publisher, Any]] = []
                if step < 2:
                    sent = [(self.pubs[t], d) for t, d in msgs]
                    if self.clock_pub is not None and self.clock_mode == 'stamps':
                        clock = Clock()
                        ns_to_stamp(log_ns, clock.clock)
                        sent.insert(0, (self.clock_pub, clock))
                self.handshake.keep_early(step, sent)
                self._wait_step(self.handshake, step, last=False)
            elif self.rate == 0:
                self._wait_acked(used)
            self._progress(log_ns, result.steps)
        if self.handshake is not None and result.last_ns is not None:
            self._wait_step(self.handshake, result.last_ns // self.period_ns, last=True)

    def end_run(self) -> None:
        """Tell the lockstep nodes the run is over (``/vswt/run_end``), as the clock does."""
        if self.handshake is not None:
            self.handshake.end_run(NODE_NAME)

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

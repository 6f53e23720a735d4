"""Simulation clock: steps the whole graph in lockstep on ``/clock``, seeing progress in the data.

Before step 0 it waits until the ROS graph shows every expected endpoint: a publisher of
each step topic (a named node, or any node for an external one) and each expected
subscription (the nodes' inputs, the recorder's), and its own endpoints matched. Then it
publishes ``/clock`` = ``t_k = k * control_period`` for ``k = 0 .. N-1`` with
``N = round(horizon / control_period)``. Step ``k + 1`` is published when the gate topic
(``/command``, the last of the chain) of ``t_k`` has arrived and the recorder holds every
expected message up to step ``k + 1 - recorder_window`` (its ``/vswt/recorder_ack``). The
recorder's status (2 Hz) counts too: a gate message it holds but the clock lost (its
writer died before DDS repaired the loss) still lets the next step start, so the step
that times out is the one a node did not finish.

Start-up: if step 0 or 1 makes no progress for ``reoffer_period``, the clock publishes
``/clock`` of those steps again (:mod:`.clock_lockstep` says why).

Failure: a step that does not complete within ``step_timeout`` (wall seconds) stops the
run with one line naming the publishers of the missing topics (from the recorder's status
and the ROS graph: ``get_publishers_info_by_topic``; a topic whose publisher is gone is
"no node publishes it any more"). A FAULT on ``/vswt/events`` stops it with the node's
reason once the recorder has it. Exit codes: ``vswt_common.exit_codes.ExitCode`` (128 + N:
stopped by signal N, the run end still sent). Its account of the steps: :mod:`.clock_lockstep`.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from vswt_common import schemas, topics
from vswt_common.descriptors import declare_all
from vswt_common.exit_codes import ExitCode
from vswt_common.lockstep import NodeSetup, leading_stamp_ns, ns_to_stamp, period_to_ns
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, StepAck, StepTiming

from .children import signal_name
from .clock_lockstep import (
    ANY_NODE,
    REOFFERED_STEPS,
    Move,
    StepLedger,
    parse_endpoints,
    write_stats_file,
)
from .pacing import Pacer, scheduling, set_timer_slack
from .progress import FAULT_CONFIRM_S, ProgressFile
from .progress_bar import ProgressBar

__all__ = ['ANY_NODE', 'REOFFERED_STEPS', 'ClockNode', 'main', 'parse_endpoints']

EXIT_OK, EXIT_FAULT, EXIT_STEP_TIMEOUT, EXIT_DISCOVERY_TIMEOUT, EXIT_BAD_INPUT = (
    ExitCode.OK, ExitCode.FAULT, ExitCode.STEP_TIMEOUT, ExitCode.DISCOVERY_TIMEOUT,
    ExitCode.BAD_INPUT)


class ClockNode(Node):
    """Publishes ``/clock`` one step at a time, as soon as the data shows the last is done."""

    def __init__(self, setup: NodeSetup, name: str = 'clock'):
        super().__init__(name)
        v = setup.values
        self.params = v
        declare_all(self, v, schemas.schema_for(setup.node_name))
        self.period_ns = period_to_ns(v['control_period'])
        self.n_steps = max(1, int(round(v['horizon'] * 1e9 / self.period_ns)))
        #: (topic, every N steps) of each expected step topic
        self.step_periods = [topics.step_topic_period(t, 'clock.step_topics')
                             for t in v['step_topics']]
        self.step_topics = [topic for topic, _every in self.step_periods]
        self.publishers_expected = parse_endpoints(v['publishers'])
        self.subscribers_expected = parse_endpoints(v['subscribers'])
        self.gate: str = v['gate_topic']
        self.recorder: str = v['recorder']
        self.last_step_node: str = v['last_step_node']
        self.window = v['recorder_window']
        #: the steps published and completed (ROS-free)
        self.ledger = StepLedger(self.n_steps, gate=self.gate, recorder=self.recorder,
                                 last_step_node=self.last_step_node, window=self.window,
                                 step_periods=self.step_periods)
        self.finished = False
        self.exit_code: int = EXIT_OK
        self.message = ''
        # the last step, the last progress (gate or recorder), the recorder's last word
        self._t_step = self._t_moved = self._t_status = time.monotonic()
        self._t_reoffer = 0.0
        self._t_start: float | None = None
        self._t_end: float | None = None
        self._bar = ProgressBar(bool(v['progress']))
        self._seen_publishers: dict[str, set[str]] = {}   # topic -> nodes seen publishing it
        #: the steps completed, for the launcher's watch on a frozen clock
        self._progress_file = ProgressFile(v['progress_file'])
        self._progress_file.update(0, force=True)
        self._pub = self.create_publisher(Clock, topics.CLOCK, topics.step_qos())
        self._end_pub = self.create_publisher(StepAck, topics.RUN_END, topics.event_qos())
        self._fault: tuple[float, str] | None = None  # (time, message) waiting to be recorded
        self._fault_recorded = False  # the recorder confirmed a fault before it reached us
        self._msg = Clock()
        self._pacer: Pacer | None = None   # real-time pacing (vswt run --realtime)
        self._timed = -1              # last step whose timing was recorded
        if v['realtime_factor'] > 0.0:
            set_timer_slack(1)       # wake up on time, not up to 50 us after it
            self._pacer = Pacer(self.period_ns, v['realtime_factor'], capacity=self.n_steps,
                                spin_ns=int(round(v['realtime_spin_us'] * 1e3)))
            self._timing_pub = self.create_publisher(StepTiming, v['timing_topic'],
                                                     topics.step_qos())
            self._timing = StepTiming()
        self._gate_sub = None
        if self.gate:   # raw: only the stamp at the head of the CDR payload is read
            self._gate_sub = self.create_subscription(Command, self.gate, self._on_gate,
                                                      topics.input_qos(), raw=True)
        self.create_subscription(StepAck, topics.EVENTS, self._on_event, topics.event_qos())
        self._recorder_sub = self.create_subscription(
            StepAck, topics.RECORDER_ACK, self._on_recorder, topics.event_qos()) \
            if self.recorder else None
        #: the user's controller section, checked against its node before step 0
        from .param_check import check_of
        self._param_check = check_of(self, v)
        self._t_discovery = time.monotonic()
        self.create_timer(0.05, self._watchdog, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    @property
    def _step(self) -> int:
        """The last step published (-1 before step 0)."""
        return self.ledger.step

    # -- readiness ------------------------------------------------------------------------
    def _waiting_for(self) -> list[str]:
        """Return what the graph still lacks before step 0 (empty: ready)."""
        waiting = []
        for topic, node in self.publishers_expected:
            names = {i.node_name for i in self.get_publishers_info_by_topic(topic)}
            if node == ANY_NODE and not names:
                waiting.append(f'a node publishing {topic}')
            elif node != ANY_NODE and node not in names:
                waiting.append(f"'{node}' (publisher of {topic})")
            else:
                self._seen_publishers.setdefault(topic, set()).update(names)
        for topic, node in self.subscribers_expected:
            names = {i.node_name for i in self.get_subscriptions_info_by_topic(topic)}
            if node not in names and not (node == ANY_NODE and names):
                waiting.append(f"'{node}' (subscriber of {topic})")
        readers = sum(1 for t, _n in self.subscribers_expected if t == topics.CLOCK)
        if not waiting and self._pub.get_subscription_count() < readers:
            waiting.append(f'{topics.CLOCK} subscribers matched')
        if not waiting and self._gate_sub is not None and \
                self._gate_sub.get_publisher_count() < 1:
            waiting.append(f'{self.gate} publisher matched')
        if not waiting and self._recorder_sub is not None and \
                self._recorder_sub.get_publisher_count() < 1:
            waiting.append(f'{topics.RECORDER_ACK} publisher matched')
        return waiting

    def _parameters_checked(self) -> bool:
        """Check the user's node's section once the graph is up (False: not yet, or refused)."""
        check = self._param_check
        if check is None or check.poll():
            return check is None
        self._param_check = None
        if check.warning:
            print(f'vswt-clock: warning: {check.warning}', file=sys.stderr, flush=True)
        if check.error:
            self._stop(EXIT_BAD_INPUT, check.error)
        return check.error is None

    def _maybe_start(self) -> None:
        if self._step < 0 and not self.finished and not self._waiting_for() \
                and self._parameters_checked():
            self._t_start = time.monotonic()
            self._t_moved = self._t_start
            self._bar.start()
            self._publish(0)

    # -- progress -------------------------------------------------------------------------
    def _on_gate(self, data: bytes) -> None:
        stamp = leading_stamp_ns(data)
        if self.finished or stamp is None:
            return
        self._gate_reached(stamp // self.period_ns)

    def _gate_reached(self, k: int) -> None:
        """Step ``k``'s gate message is in: at the clock, or (its status) at the recorder."""
        if self.ledger.gate_reached(k):
            self._t_moved = time.monotonic()
            if self._pacer is not None:
                self._finished_upto(k)
            self._try_advance()

    def _on_event(self, msg: StepAck) -> None:
        if self.finished:
            return
        if msg.kind == StepAck.STEP_DONE:
            # the word that the last step's work after its data (the plant's integration
            # of the last command) is over, without a fault
            if msg.node == self.last_step_node and int(msg.step) == self.n_steps - 1:
                self.ledger.last_step_said = True
                self._t_moved = time.monotonic()
                self._try_advance()
            return
        if msg.kind != StepAck.FAULT:
            return
        # the faulted step is not completed, whatever the data of it that arrived
        self.ledger.fault_at(int(msg.step))
        text = (f'run stopped at step {msg.step} (t = '
                f'{msg.step * self.period_ns * 1e-9:.3f} s) by {msg.node}: {msg.error}')
        if self.recorder and self._fault is None and not self._fault_recorded:
            self._fault = (time.monotonic(), text)   # stop once the bag holds it
        elif self._fault is None:
            self._stop(EXIT_FAULT, text)             # no recorder, or it holds it already

    def _on_recorder(self, msg: StepAck) -> None:
        if self.finished:
            return
        if msg.kind == StepAck.FAULT:
            if msg.node == self.recorder:
                self._stop(EXIT_FAULT, f'recorder failed at step {msg.step}: {msg.error}')
            elif self._fault is not None:
                self._stop(EXIT_FAULT, self._fault[1])      # the fault is in the bag
            else:
                # the recorder saw the fault before the clock did: remember its word
                self._fault_recorded = True
            return
        self._t_status = time.monotonic()
        if msg.topics:
            self.ledger.status = dict(zip(msg.topics, msg.counts, strict=False))
            held = self.ledger.status.get(self.gate) if self.gate else None
            if held is not None:
                # the recorder holds the gate message of a step the clock has not seen: a
                # sample lost to the clock alone (its writer died before repairing it)
                self._gate_reached(int(held) - 1)
        step = int(msg.step) - 1        # msg.step: steps recorded completely
        if self.ledger.recorded_upto(step):
            self._t_moved = time.monotonic()
            if self._pacer is not None and not self.gate:
                self._finished_upto(min(step, self._step))
            self._try_advance()

    def _try_advance(self) -> None:
        if self.finished or self._fault is not None:
            return
        move = self.ledger.next_move()
        if move is Move.NEXT:
            self._publish(self._step + 1)
        elif move is Move.FINISH:
            if self._pacer is not None:
                self._pacer.wait(self.n_steps)     # a paced run lasts its horizon / factor
            self._t_end = time.monotonic()
            self._progress(force=True)
            self._stop(EXIT_OK, '')

    def _finished_upto(self, k: int) -> None:
        """Record the end of every step up to ``k`` and publish its timing (paced runs)."""
        pacer, msg = self._pacer, self._timing
        assert pacer is not None, 'a step timing without real-time pacing'
        while self._timed < k:
            self._timed += 1
            j = self._timed
            pacer.step_finished(j)
            late, duration, overrun = pacer.step_record(j)
            ns_to_stamp(j * self.period_ns, msg.header.stamp)
            msg.step = j
            msg.lateness_ms = late * 1e-6
            msg.duration_ms = duration * 1e-6
            msg.overrun = overrun
            self._timing_pub.publish(msg)

    def _publish(self, k: int) -> None:
        if self._pacer is not None:
            self._pacer.wait(k)                 # never before t0 + k T / factor
            self._pacer.step_started(k)
        self.ledger.step = k
        self._t_step = time.monotonic()
        ns_to_stamp(k * self.period_ns, self._msg.clock)
        self._pub.publish(self._msg)

    def _reoffer(self) -> None:
        """Publish ``/clock`` of the start-up steps again (a sample lost to discovery)."""
        msg = Clock()
        for k in range(0, min(self._step, REOFFERED_STEPS - 1) + 1):
            ns_to_stamp(k * self.period_ns, msg.clock)
            self._pub.publish(msg)
        self._t_reoffer = time.monotonic()

    # -- supervision ----------------------------------------------------------------------
    def _watchdog(self) -> None:
        if self.finished:
            return
        now = time.monotonic()
        self._progress_file.update(self.ledger.done() + 1)
        if self._fault is not None:
            if now - self._fault[0] > FAULT_CONFIRM_S:
                self._stop(EXIT_FAULT, self._fault[1] + ' (the recorder did not confirm it '
                           'recorded the fault)')
            return
        if self._step < 0:
            self._maybe_start()
            if self._step >= 0 or self.finished:
                return
            if now - self._t_discovery > self.params['discovery_timeout']:
                missing = ', '.join(self._waiting_for() or [
                    self._param_check.waiting() if self._param_check else 'nothing'])
                self._stop(EXIT_DISCOVERY_TIMEOUT,
                           f'not ready within {self.params["discovery_timeout"]:g} s: waiting '
                           f'for {missing}; check that they started (their logs) and share '
                           f'ROS_DOMAIN_ID')
            return
        self._progress()
        if self.ledger.done() < REOFFERED_STEPS - 1 and now - max(
                self._t_moved, self._t_reoffer) > self.params['reoffer_period']:
            self._reoffer()
        if now - max(self._t_step, self._t_moved) > self.params['step_timeout']:
            self._step_timeout()

    def _step_timeout(self) -> None:
        """Stop the run: one line naming the step and who did not publish for it."""
        # a recorder that is gone, or silent although it reports twice a second (a killed
        # process stays in the graph until DDS notices its lease has expired)
        silent = time.monotonic() - self._t_status > min(5.0, self.params['step_timeout'] / 2)
        recorder_gone = self._recorder_sub is not None and (
            self._recorder_sub.get_publisher_count() == 0 or silent)

        def publishers_now(topic: str) -> list[str]:
            return sorted({i.node_name for i in self.get_publishers_info_by_topic(topic)}
                          - {self.get_name()})

        self._stop(EXIT_STEP_TIMEOUT, self.ledger.stall_line(
            recorder_gone=recorder_gone, publishers_now=publishers_now,
            seen=self._seen_publishers, period_ns=self.period_ns,
            step_timeout_s=self.params['step_timeout']))

    def interrupted(self, signum: int) -> None:
        """Handle a stop signal ending the clock's process: end the run, saying where it stopped.

        The run end reaches every node (they finish and the recorder closes the bag); the
        exit code is ``128 + signum``, never "done".
        """
        if not self.finished:
            self._stop(128 + signum, f'stopped by {signal_name(signum)} '
                                     f'{self.ledger.position(self._step, self.period_ns)}')

    def _stop(self, code: int, message: str) -> None:
        self.finished = True
        self.exit_code = code
        self.message = message
        self._progress_file.update(self.ledger.done() + 1, force=True)
        end = StepAck()
        end.kind = StepAck.RUN_END
        end.node = self.get_name()
        end.step = max(self.ledger.done(), 0)
        end.error = message
        self._end_pub.publish(end)
        if message and code != EXIT_BAD_INPUT:   # bad input: the launcher's one line says it
            self._bar.end_line()
            print(f'vswt-clock: {message}', file=sys.stderr, flush=True)

    def _progress(self, force: bool = False) -> None:
        done = self.ledger.done() + 1
        self._bar.show(done / self.n_steps, done * self.period_ns * 1e-9,
                       self.n_steps * self.period_ns * 1e-9, done, force=force)

    def stats(self) -> dict[str, Any]:
        """Return the steps done and wall time of the stepping phase (after discovery)."""
        end = self._t_end or time.monotonic()
        wall = (end - self._t_start) if self._t_start else 0.0
        done = self.ledger.done() + 1
        stats: dict[str, Any] = {'steps': done, 'wall_time': wall,
                                 'steps_per_second': done / wall if wall > 0 else 0.0}
        if self._pacer is not None:
            stats['realtime'] = self._pacer.summary().as_dict()
            stats['scheduling'] = scheduling()      # as the kernel has it, not as asked
        return stats

    def close(self) -> None:
        """Let the run end reach every node, and write the stats file if one was asked for."""
        from rclpy.duration import Duration
        try:
            self._end_pub.wait_for_all_acked(Duration(seconds=2.0))
        except Exception:  # context already shut down (Ctrl-C): nothing more to deliver
            pass
        if self.params['stats_file']:   # a full disk: one line; the launcher judges the bag
            write_stats_file(self.params['stats_file'], {
                **self.stats(), 'exit_code': self.exit_code, 'message': self.message})


def main(argv: list[str] | None = None) -> None:
    """Run the clock node (console script)."""
    raise SystemExit(run_standalone('vswt-clock', 'clock', ClockNode, argv))


if __name__ == '__main__':
    main()

"""Real-time pacing of the lockstep clock, and its timing figures (ROS-free).

In a paced run (``vswt run --realtime FACTOR``) the clock starts step ``k`` no earlier than
its deadline

    d_k = t_0 + k T / FACTOR        (wall time, integer nanoseconds)

where ``T`` is the control period and ``t_0`` the wall time at which step 0 was due. The
deadlines are computed from ``t_0``, never from the previous step, so waiting does not
drift: a step that started late does not move the deadlines of the steps after it.
Lockstep semantics stay: a late step is started late, never skipped, so a paced run
publishes the same data as an unpaced one.

Per step the pacer records

- the *lateness* ``s_k - d_k`` (actual start minus deadline, >= 0 up to timer resolution;
  negative values cannot occur because a step never starts before its deadline), and
- whether the step finished before the next deadline ``d_{k+1}``; a step that did not is an
  *overrun*.

The figures are those Gazebo, PX4 SITL and ros2_control users ask for: the achieved
real-time factor (simulated time over wall time), the lateness percentiles and the count
and share of overruns.

How close to its deadline a step starts depends on the operating system more than on this
module: the sleep wakes up after the kernel's timer slack (50 us by default; the clock sets
its own to 1 ns, :func:`set_timer_slack`) and once the scheduler gives the clock a core. The
pacer sleeps until ``spin_ns`` before the deadline and spins for the rest, so a wake-up late
by less than that costs nothing. A step that overruns is the graph's doing: on a loaded
machine the nodes wait for a core. ``vswt run --realtime --rt-priority N`` runs every node
of the graph under ``SCHED_FIFO`` priority N (:func:`check_rt_priority`,
:func:`set_rt_priority`), as ros2_control's controller manager does, so that ordinary
processes can no longer take the cores from it.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def parse_factor(text: str | float) -> float:
    """Check a real-time factor (``--realtime FACTOR``).

    Parameters
    ----------
    text : str or float
        The factor as given on the command line.

    Returns
    -------
    float
        The factor, finite and > 0.

    Raises
    ------
    ValueError
        With a one-line message naming the value and the allowed range.
    """
    try:
        factor = float(text)
    except (TypeError, ValueError):
        raise ValueError(f'--realtime {text!r} is not a number; give a factor > 0, '
                         'e.g. --realtime 1 (wall time = simulated time)') from None
    if not math.isfinite(factor) or factor <= 0.0:
        raise ValueError(f'--realtime {text} is out of range; give a finite factor > 0 '
                         '(1 = real time, 2 = twice as fast, 0.5 = half speed)')
    return factor


@dataclass(frozen=True)
class TimingSummary:
    """The timing figures of a paced run.

    Attributes
    ----------
    steps : int
        Steps started.
    factor : float
        The requested real-time factor.
    achieved_factor : float
        Simulated time ``n T`` over the wall time from ``t_0`` to the end of the last
        step, or to the deadline ``d_n`` if it ended earlier (NaN before any step
        finished).
    lateness_p50_ms, lateness_p95_ms, lateness_p99_ms, lateness_max_ms : float
        Percentiles and maximum of the step start lateness [ms].
    overruns : int
        Steps that had not finished by the next step's deadline.
    overrun_share : float
        ``overruns / steps``.
    """

    steps: int
    factor: float
    achieved_factor: float
    lateness_p50_ms: float
    lateness_p95_ms: float
    lateness_p99_ms: float
    lateness_max_ms: float
    overruns: int
    overrun_share: float

    def as_dict(self) -> dict:
        """Return the figures as a JSON-ready mapping (the ``realtime`` entry of summary.json)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def lines(self) -> list[str]:
        """Return the printed summary lines."""
        return [
            f'real time: factor {self.factor:g} asked, {self.achieved_factor:.4f} achieved; '
            f'{self.steps} steps',
            f'  lateness p50 {self.lateness_p50_ms:.3f} ms   p95 {self.lateness_p95_ms:.3f} ms'
            f'   p99 {self.lateness_p99_ms:.3f} ms   max {self.lateness_max_ms:.3f} ms',
            f'  overruns {self.overruns} ({100.0 * self.overrun_share:.3f} % of steps)',
        ]


#: Highest ``SCHED_FIFO`` priority allowed (the kernel's range is 1-99; 99 is left to the
#: kernel's own threads, as ros2_control's guidance does).
RT_PRIORITY_MAX = 98


def set_timer_slack(slack_ns: int = 1) -> bool:
    """Set the calling thread's timer slack [ns] (``prctl(PR_SET_TIMERSLACK)``).

    The kernel may wake a sleeping thread up to its slack after the requested time (50 us by
    default). Returns False where the call is not available (not Linux).
    """
    from .linux import PR_SET_TIMERSLACK, prctl
    try:
        prctl(PR_SET_TIMERSLACK, max(1, int(slack_ns)))
    except OSError:
        return False
    return True


def set_rt_priority(priority: int) -> None:
    """Run the calling thread (and the threads it starts later) under ``SCHED_FIFO``.

    Parameters
    ----------
    priority : int
        1 .. :data:`RT_PRIORITY_MAX`; 0 leaves the scheduling as it is.

    Raises
    ------
    PermissionError
        Where the user may not use real-time scheduling.
    """
    if priority > 0:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))


def scheduling() -> str:
    """Return the calling thread's scheduling policy and priority, e.g. ``'SCHED_FIFO 50'``."""
    policy = os.sched_getscheduler(0)
    names = {getattr(os, n): n for n in ('SCHED_OTHER', 'SCHED_FIFO', 'SCHED_RR',
                                         'SCHED_BATCH', 'SCHED_IDLE') if hasattr(os, n)}
    return f'{names.get(policy, str(policy))} {os.sched_getparam(0).sched_priority}'


def check_rt_priority(text: str | int) -> int:
    """Check ``--rt-priority N`` before anything starts: the range and the permission.

    The permission is tried on the calling thread, which is put back to its policy at once.

    Returns
    -------
    int
        The priority (1 .. :data:`RT_PRIORITY_MAX`).

    Raises
    ------
    ValueError
        With a one-line message naming the problem and the fix.
    """
    try:
        priority = int(text)
    except (TypeError, ValueError):
        raise ValueError(f'--rt-priority {text!r} is not an integer; give 1-{RT_PRIORITY_MAX}, '
                         'e.g. --rt-priority 50') from None
    if not 1 <= priority <= RT_PRIORITY_MAX:
        raise ValueError(f'--rt-priority {priority} is out of range; give 1-{RT_PRIORITY_MAX} '
                         '(SCHED_FIFO priority of every node of the graph)')
    if not hasattr(os, 'SCHED_FIFO'):
        raise ValueError('--rt-priority: this system has no SCHED_FIFO scheduling; run '
                         'without --rt-priority')
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        set_rt_priority(priority)
    except PermissionError:
        raise ValueError(f'--rt-priority {priority}: this user may not use real-time '
                         'scheduling (it needs CAP_SYS_NICE, root, or an rtprio limit in '
                         '/etc/security/limits.conf); run without --rt-priority') from None
    finally:
        os.sched_setscheduler(0, policy, param)
    return priority


class Pacer:
    """Deadlines and timing record of a clock paced against the wall clock.

    Parameters
    ----------
    period_ns : int
        Control period ``T`` [ns] (simulated).
    factor : float
        Real-time factor: simulated seconds per wall second (> 0).
    now_ns : callable, optional
        Monotonic wall clock [ns]; ``time.monotonic_ns`` by default (tests pass a fake).
    capacity : int, optional
        Steps to reserve room for (the run's step count); the record grows past it.
    spin_ns : int, optional
        :meth:`wait` sleeps until this long before the deadline and spins on the clock for
        the rest (0: sleep only). It absorbs the sleep's wake-up latency at the cost of a
        core for that long per step.
    """

    def __init__(self, period_ns: int, factor: float = 1.0,
                 now_ns: Callable[[], int] = time.monotonic_ns, capacity: int = 1024,
                 spin_ns: int = 0):
        if period_ns <= 0:
            raise ValueError(f'control period {period_ns} ns must be > 0')
        self.factor = parse_factor(factor)
        self.period_ns = int(period_ns)
        self._now = now_ns
        if spin_ns < 0:
            raise ValueError(f'spin time {spin_ns} ns must be >= 0')
        self.spin_ns = int(spin_ns)
        self._t0: int | None = None
        n = max(1, int(capacity))
        self._lateness = np.zeros(n, dtype=np.int64)
        self._finished = np.zeros(n, dtype=np.int64)
        self._started = 0          # steps started (k = 0 .. started-1)
        self._done = -1            # last step marked finished

    @property
    def started(self) -> bool:
        """Whether step 0 has been started (``t_0`` is set)."""
        return self._t0 is not None

    def deadline_ns(self, k: int) -> int:
        """Wall time [ns] before which step ``k`` must not start: ``t_0 + k T / factor``."""
        if self._t0 is None:
            raise RuntimeError('the pacer has not started: call start() at step 0')
        return self._t0 + int(round(k * self.period_ns / self.factor))

    def start(self) -> None:
        """Set ``t_0`` to now: step 0 is due at once."""
        self._t0 = self._now()

    def remaining_ns(self, k: int) -> int:
        """Wall time [ns] left until step ``k`` is due (<= 0: due now)."""
        return self.deadline_ns(k) - self._now()

    def wait(self, k: int, sleep: Callable[[float], None] = time.sleep) -> None:
        """Block until step ``k`` is due (a non-drifting sleep to its absolute deadline).

        Sleeps until ``spin_ns`` before the deadline, then spins. Waiting for step 0 of a
        pacer not yet started starts it: step 0 is due at once.
        """
        if self._t0 is None and k == 0:
            self.start()
        while True:
            left = self.remaining_ns(k)
            if left <= 0:
                return
            if left > self.spin_ns:
                sleep((left - self.spin_ns) * 1e-9)

    def step_started(self, k: int) -> int:
        """Record that step ``k`` starts now; returns its lateness [ns].

        Steps must be started in order 0, 1, 2, ...; step 0 sets ``t_0`` if
        :meth:`start` was not called.
        """
        if k != self._started:
            raise ValueError(f'step {k} started out of order (expected {self._started})')
        if self._t0 is None:
            self.start()
        now = self._now()
        late = now - self.deadline_ns(k)
        if k >= len(self._lateness):
            grow = len(self._lateness)
            self._lateness = np.concatenate([self._lateness, np.zeros(grow, np.int64)])
            self._finished = np.concatenate([self._finished, np.zeros(grow, np.int64)])
        self._lateness[k] = late
        self._started = k + 1
        return int(late)

    def step_finished(self, k: int) -> bool:
        """Record that step ``k`` has finished now; returns True if it overran.

        A step overruns when it finishes after the deadline of step ``k + 1``.
        """
        if not 0 <= k < self._started:
            raise ValueError(f'step {k} finished but was never started')
        now = self._now()
        self._finished[k] = now
        self._done = max(self._done, k)
        return bool(now > self.deadline_ns(k + 1))

    def step_record(self, k: int) -> tuple[int, int, bool]:
        """Return (lateness [ns], duration [ns], overrun) of finished step ``k``."""
        if not 0 <= k <= self._done:
            raise ValueError(f'step {k} has not finished')
        start = self.deadline_ns(k) + int(self._lateness[k])
        finished = int(self._finished[k])
        return int(self._lateness[k]), finished - start, finished > self.deadline_ns(k + 1)

    def timings(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-step lateness [ns] and overrun flags of the finished steps."""
        n = self._done + 1
        deadlines_next = self._t0 + np.round(
            np.arange(1, n + 1) * self.period_ns / self.factor).astype(np.int64) \
            if self._t0 is not None else np.zeros(0, np.int64)
        return self._lateness[:n].copy(), self._finished[:n] > deadlines_next

    def summary(self) -> TimingSummary:
        """Return the figures over every finished step."""
        late, over = self.timings()
        n = len(late)
        if n == 0:
            nan = float('nan')
            return TimingSummary(0, self.factor, nan, nan, nan, nan, nan, 0, 0.0)
        assert self._t0 is not None, 'steps finished before the first started'
        late_ms = late * 1e-6
        p50, p95, p99 = np.percentile(late_ms, [50, 95, 99])
        # The run lasts until its last step finished, but no less than until the deadline
        # of the step after it (a paced run that keeps up takes exactly n T / factor).
        wall = (max(int(self._finished[n - 1]), self.deadline_ns(n)) - self._t0) * 1e-9
        sim = n * self.period_ns * 1e-9
        achieved = sim / wall if wall > 0 else float('inf')
        return TimingSummary(
            steps=n, factor=self.factor, achieved_factor=float(achieved),
            lateness_p50_ms=float(p50), lateness_p95_ms=float(p95),
            lateness_p99_ms=float(p99), lateness_max_ms=float(late_ms.max()),
            overruns=int(over.sum()), overrun_share=float(over.sum()) / n)

"""Real-time pacing: deadlines, lateness, overruns and the achieved factor (vswt_bringup.pacing)."""

import errno
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from vswt_bringup.pacing import Pacer, check_rt_priority, parse_factor, scheduling

MS = 1_000_000


class FakeClock:
    """A wall clock that moves only when told to (sleep advances it exactly)."""

    def __init__(self, start=5_000 * MS):
        self.t = start

    def __call__(self):
        return self.t

    def sleep(self, seconds):
        self.t += int(round(seconds * 1e9))


@pytest.mark.parametrize('factor, period_ms, k, expected_ms',
                         [(1.0, 10, 3, 30), (2.0, 10, 3, 15), (0.5, 10, 3, 60),
                          (1.0, 1, 1000, 1000)])
def test_deadline_is_t0_plus_k_period_over_factor(factor, period_ms, k, expected_ms):
    clock = FakeClock()
    pacer = Pacer(period_ms * MS, factor, now_ns=clock)
    pacer.start()
    assert pacer.deadline_ns(k) - clock.t == expected_ms * MS


def test_wait_does_not_drift_after_a_late_step():
    clock = FakeClock()
    pacer = Pacer(10 * MS, 1.0, now_ns=clock)
    pacer.start()
    assert pacer.step_started(0) == 0
    clock.t += 25 * MS                         # step 0 takes 25 ms: steps 1 and 2 are late
    assert pacer.step_finished(0) is True      # finished after d_1 = 10 ms
    pacer.wait(1, sleep=clock.sleep)           # no sleep: already due
    assert pacer.step_started(1) == 15 * MS
    pacer.step_finished(1)
    pacer.wait(2, sleep=clock.sleep)
    assert pacer.step_started(2) == 5 * MS
    pacer.step_finished(2)
    pacer.wait(3, sleep=clock.sleep)           # back on the grid: d_3 = t0 + 30 ms
    assert pacer.step_started(3) == 0
    assert clock.t - pacer.deadline_ns(0) == 30 * MS


def test_summary_of_a_run_that_keeps_up():
    clock = FakeClock()
    pacer = Pacer(10 * MS, 1.0, now_ns=clock, capacity=4)  # grows past its capacity
    pacer.start()
    for k in range(100):
        pacer.wait(k, sleep=clock.sleep)
        clock.t += (k % 10) * 100_000          # started 0 .. 0.9 ms late
        pacer.step_started(k)
        clock.t += 2 * MS
        assert pacer.step_finished(k) is False
    s = pacer.summary()
    assert s.steps == 100 and s.overruns == 0 and s.overrun_share == 0.0
    assert s.achieved_factor == pytest.approx(1.0, abs=1e-12)
    assert s.lateness_max_ms == pytest.approx(0.9)
    assert s.lateness_p50_ms == pytest.approx(np.percentile(np.arange(10) * 0.1, 50))
    late, over = pacer.timings()
    assert late.shape == (100,) and not over.any()


def test_summary_counts_overruns_and_a_slow_factor():
    clock = FakeClock()
    pacer = Pacer(10 * MS, 1.0, now_ns=clock)
    pacer.start()
    for k in range(10):
        pacer.wait(k, sleep=clock.sleep)
        pacer.step_started(k)
        clock.t += (20 if k in (3, 7) else 1) * MS
        pacer.step_finished(k)
    s = pacer.summary()
    # steps 3 and 7 end 10 ms after the next deadline, so steps 4 and 8 start late and
    # end 1 ms after theirs: four overruns; the run catches up and ends on d_10.
    _, over = pacer.timings()
    assert np.flatnonzero(over).tolist() == [3, 4, 7, 8]
    assert s.overruns == 4 and s.overrun_share == pytest.approx(0.4)
    assert s.achieved_factor == pytest.approx(1.0)
    assert 'overruns 4 (40.000 % of steps)' in '\n'.join(s.lines())


def test_a_run_slower_than_real_time_reports_its_factor():
    clock = FakeClock()
    pacer = Pacer(10 * MS, 1.0, now_ns=clock)
    for k in range(20):
        pacer.wait(k, sleep=clock.sleep)
        pacer.step_started(k)
        clock.t += 15 * MS
        pacer.step_finished(k)
    s = pacer.summary()
    assert s.achieved_factor == pytest.approx(10 / 15)
    assert s.overruns == 20 and s.lateness_max_ms == pytest.approx(19 * 5)


def test_steps_must_start_in_order_and_finish_after_start():
    pacer = Pacer(10 * MS, 1.0, now_ns=FakeClock())
    with pytest.raises(ValueError, match='out of order'):
        pacer.step_started(1)
    with pytest.raises(ValueError, match='never started'):
        pacer.step_finished(0)
    assert math.isnan(pacer.summary().achieved_factor)


@pytest.mark.parametrize('text', ['-1', '0', 'nan', 'inf', 'fast'])
def test_bad_factor_is_one_line_naming_the_value(text):
    with pytest.raises(ValueError) as err:
        parse_factor(text)
    assert text in str(err.value) and '\n' not in str(err.value) and '> 0' in str(err.value)


def test_real_sleep_is_not_early():
    pacer = Pacer(2 * MS, 1.0)
    pacer.start()
    for k in range(5):
        pacer.wait(k)
        assert pacer.step_started(k) >= 0
        pacer.step_finished(k)


class TickingClock(FakeClock):
    """A fake clock that also moves by ``tick`` on every reading (a spinning caller)."""

    def __init__(self, tick):
        super().__init__()
        self.tick = tick
        self.slept = []

    def __call__(self):
        self.t += self.tick
        return self.t

    def sleep(self, seconds):
        self.slept.append(seconds)
        super().sleep(seconds)


def test_wait_sleeps_to_the_spin_margin_then_spins_to_the_deadline():
    clock = TickingClock(tick=10_000)                 # 10 us per reading
    pacer = Pacer(10 * MS, 1.0, now_ns=clock, spin_ns=300_000)
    pacer.start()
    pacer.step_started(0)
    pacer.step_finished(0)
    pacer.wait(1, sleep=clock.sleep)
    assert pacer.step_started(1) in range(0, 30_000)   # within a few readings of d_1
    # one sleep, to 300 us before the deadline; the rest was spent reading the clock
    assert len(clock.slept) == 1
    assert clock.slept[0] == pytest.approx(9.7e-3, abs=50e-6)


def test_a_negative_spin_is_refused():
    with pytest.raises(ValueError, match='spin time -1 ns'):
        Pacer(10 * MS, 1.0, spin_ns=-1)


@pytest.mark.parametrize('text, words', [('0', 'out of range'), ('99', 'out of range'),
                                         ('x', 'not an integer'), ('1.5', 'not an integer')])
def test_bad_rt_priority_is_one_line_naming_the_value(text, words):
    with pytest.raises(ValueError) as err:
        check_rt_priority(text)
    assert words in str(err.value) and text in str(err.value) and '\n' not in str(err.value)


def test_rt_priority_without_the_permission_names_the_fix(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, 'Operation not permitted')
    real = os.sched_setscheduler
    calls = []

    def setscheduler(pid, policy, param):
        calls.append(policy)
        if policy == os.SCHED_FIFO:
            refuse()
        real(pid, policy, param)
    monkeypatch.setattr(os, 'sched_setscheduler', setscheduler)
    with pytest.raises(ValueError) as err:
        check_rt_priority(50)
    assert 'may not use real-time scheduling' in str(err.value)
    assert 'CAP_SYS_NICE' in str(err.value) and 'without --rt-priority' in str(err.value)
    assert calls[-1] != os.SCHED_FIFO                 # the policy was put back


def test_a_permitted_rt_priority_is_tried_and_put_back():
    before = scheduling()
    try:
        priority = check_rt_priority(10)
    except ValueError as exc:
        pytest.skip(f'real-time scheduling not permitted here: {exc}')
    assert priority == 10 and scheduling() == before


def test_set_timer_slack_sets_the_threads_slack():
    """In a process of its own: the kernel reports the slack asked for, in ns."""
    code = ('from vswt_bringup.pacing import set_timer_slack\n'
            'assert set_timer_slack(1234)\n'
            'print(open("/proc/self/timerslack_ns").read().strip())\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.strip() == '1234'


def test_prctl_reports_a_failed_call():
    from vswt_bringup.linux import prctl
    with pytest.raises(OSError) as err:
        prctl(-1)                       # no such option
    assert err.value.errno == errno.EINVAL

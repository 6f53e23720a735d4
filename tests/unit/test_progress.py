"""The progress files and the launcher's watch on them (vswt_bringup.progress)."""

import os
import signal
import subprocess
import sys
import time

import pytest

from vswt_bringup import children
from vswt_bringup.progress import (
    FAULT_CONFIRM_S,
    ProgressFile,
    ProgressWatch,
    process_state,
    progress_limits,
    read_progress,
)


def test_progress_file_round_trip_and_throttle(tmp_path):
    path = str(tmp_path / 'progress' / 'clock.txt')
    pf = ProgressFile(path)
    assert read_progress(path) is None
    pf.update(0, force=True)
    assert read_progress(path) == 0
    pf.update(5)                 # within WRITE_EVERY_S of the last write: not yet
    assert read_progress(path) == 0
    pf.update(7, force=True)
    assert read_progress(path) == 7
    assert not os.path.exists(path + '.tmp')
    ProgressFile('').update(3, force=True)       # no file: a no-op


def test_limits_cover_the_clock_own_timeouts():
    limits = progress_limits(20.0, 60.0, 5.0)
    assert limits.before_step0_s == 65.0
    assert limits.per_step_s == 25.0
    # the clock may wait FAULT_CONFIRM_S for the recorder's word on a fault
    assert progress_limits(1.0, 60.0, 2.0).per_step_s == FAULT_CONFIRM_S + 2.0
    # a paced run's step lasts T / factor on purpose
    assert progress_limits(20.0, 60.0, 5.0, 0.01, 0.001).per_step_s == pytest.approx(35.0)


def test_watch_names_a_file_that_stands_still(tmp_path):
    path = str(tmp_path / 'clock.txt')
    limits = progress_limits(3.0, 10.0, 1.0)     # 11 s before step 0, 6 s per step
    watch = ProgressWatch(limits, now=100.0)
    watch.add('clock', os.getpid(), path)
    watch.poll(now=105.0)
    assert watch.frozen('clock', now=110.9) is None       # no file yet: start-up limit
    pf = ProgressFile(path)
    pf.update(4, force=True)
    watch.poll(now=111.0)
    assert watch.frozen('clock', now=116.9) is None
    line = watch.frozen('clock', now=117.4)
    assert line == 'clock made no progress for 6 s (state R, running)', line
    pf.update(9, force=True)                                # it moved: no longer frozen
    watch.poll(now=117.6)
    assert watch.frozen('clock', now=118.0) is None
    assert watch.frozen('not watched') is None


def test_process_state_of_a_stopped_process():
    proc = subprocess.Popen(['sleep', '30'])
    try:
        os.kill(proc.pid, signal.SIGSTOP)
        deadline = time.monotonic() + 5
        while process_state(proc.pid)[0] != 'T' and time.monotonic() < deadline:
            time.sleep(0.01)
        assert process_state(proc.pid) == ('T', 'stopped')
    finally:
        proc.kill()
        proc.wait()
    assert process_state(proc.pid) == ('?', 'gone')


def test_a_frozen_child_is_killed_with_its_line():
    proc = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    calls = []

    def watch():
        calls.append(time.monotonic())
        return 'vswt run made no progress for 9 s (state T, stopped)' if len(calls) > 2 \
            else None
    t0 = time.monotonic()
    _out, _err, frozen = children.communicate_until_stopped(proc, watch=watch)
    assert frozen == 'vswt run made no progress for 9 s (state T, stopped)'
    assert proc.returncode == -signal.SIGKILL
    assert time.monotonic() - t0 < 10


def test_a_forced_write_of_the_same_count_is_progress(tmp_path):
    """The clock's run end (a forced write, count unchanged) restarts its stall."""
    path = str(tmp_path / 'clock.txt')
    watch = ProgressWatch(progress_limits(3.0, 10.0, 1.0), now=100.0)   # 6 s per step
    watch.add('clock', os.getpid(), path)
    pf = ProgressFile(path)
    pf.update(4, force=True)
    watch.poll(now=101.0)
    pf.update(4)                                   # unchanged, not forced: no write
    watch.poll(now=106.0)
    assert watch.frozen('clock', now=107.5) is not None
    pf.update(4, force=True)                       # the run end: rewritten
    watch.poll(now=107.6)
    assert watch.frozen('clock', now=113.0) is None
    assert watch.frozen('clock', now=113.7) is not None


def test_the_recorder_stalls_only_as_long_as_the_clock_does(tmp_path):
    """A node that dies stalls both files; the clock's step timeout, not a freeze, follows.

    The recorder's last progress lags the clock's; its stall counts from the later of
    the two, and a clock beyond its own limit is the one named.
    """
    clock, recorder = str(tmp_path / 'clock.txt'), str(tmp_path / 'recorder.txt')
    watch = ProgressWatch(progress_limits(3.0, 10.0, 1.0), now=100.0)   # 6 s per step
    watch.add('clock', os.getpid(), clock)
    watch.add('recorder', os.getpid(), recorder)
    pf_clock, pf_recorder = ProgressFile(clock), ProgressFile(recorder)
    pf_recorder.update(40, force=True)
    watch.poll(now=101.0)
    pf_clock.update(50, force=True)
    watch.poll(now=102.0)
    assert watch.frozen('recorder', now=107.5) is None      # 6.5 s its own, 5.5 s the clock's
    pf_clock.update(50, force=True)                          # the clock ends the run
    watch.poll(now=105.0)
    assert watch.frozen('recorder', now=110.5) is None
    assert watch.frozen('clock', now=110.5) is None
    # a frozen clock: the clock is named, never the recorder beside it
    assert watch.frozen('clock', now=111.5) is not None
    assert watch.frozen('recorder', now=111.5) is None
    # describe() still gives the recorder's own stall
    assert watch.describe('recorder', now=111.5).startswith('recorder made no progress for 10 s')

"""A frozen clock or recorder (``kill -STOP``) cannot hang a run.

The launcher watches the progress files of the clock and the recorder
(:mod:`vswt_bringup.progress`): one that stands still beyond the step timeout plus the
margin stops the run with one line naming the process and its state from ``/proc``, exit
code 7, a bag closed cleanly with every step up to the freeze, and no process left.
"""

import json
import os
import re
import signal
import time

import pytest
from helpers import scenario_copy, start_vswt

#: The clock's step timeout and the launcher's margin (wall s): short, so the test is, but
#: long enough for a node's first step on a busy machine (loading its compiled kernels).
STEP_TIMEOUT = 10.0
MARGIN = 3.0
#: Steps completed before the freeze.
STEPS_BEFORE_FREEZE = 150
#: Exit code of a run stopped because a process of it froze.
EXIT_FROZEN = 7
#: The step topics of the Region II SWTC graph (each once per step).
STEP_TOPICS = ('/clock', '/truth/wind', '/wind', '/rotor_speed', '/truth/plant_state',
               '/command')
PERIOD_NS = 10_000_000


def _start(tmp_path):
    scenario = scenario_copy(tmp_path, clock={'horizon': 600.0, 'step_timeout': STEP_TIMEOUT},
                             sections={'vswt': {'progress_margin': MARGIN}})
    out = tmp_path / 'run'
    return start_vswt(['run', '--scenario', scenario, '--out', out, '--no-progress']), out


def _progress(out, name):
    try:
        return int((out / 'progress' / f'{name}.txt').read_text())
    except (OSError, ValueError):
        return -1


def _wait_stepping(out, proc, steps, timeout=180.0):
    """Wait until the clock's progress file shows ``steps`` completed; return the pids."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if _progress(out, 'clock') >= steps and (out / 'processes.json').exists():
            return json.loads((out / 'processes.json').read_text())
        time.sleep(0.1)
    pytest.fail(f'the run did not complete {steps} steps within {timeout:g} s')


def _alive(pid):
    """Whether ``pid`` is a live process (a zombie counts as gone)."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] != b'Z'
    except OSError:
        return False


def _bag_steps(bag_dir):
    """Return, per step topic, the sorted steps of its messages (log time = stamp)."""
    from rosbags.highlevel import AnyReader
    steps = {}
    with AnyReader([bag_dir]) as reader:
        for conn, log_ns, _raw in reader.messages():
            if conn.topic in STEP_TOPICS:
                steps.setdefault(conn.topic, []).append(log_ns // PERIOD_NS)
    return {t: sorted(s) for t, s in steps.items()}


def _freeze_and_wait(tmp_path, victim):
    proc, out = _start(tmp_path)
    try:
        pids = _wait_stepping(out, proc, STEPS_BEFORE_FREEZE)
        os.kill(pids[victim], signal.SIGSTOP)
        t_frozen = time.monotonic()
        at_freeze = _progress(out, 'clock')
        stdout, stderr = proc.communicate(timeout=STEP_TIMEOUT + MARGIN + 90)
        waited = time.monotonic() - t_frozen
        # survivors, before any clean-up below could kill them
        survivors = {n: p for n, p in pids.items() if _alive(p)}
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
        for pid in pids.values() if 'pids' in locals() else ():
            if _alive(pid):
                os.kill(pid, signal.SIGCONT)
                os.kill(pid, signal.SIGKILL)
    return proc.returncode, stderr, stdout, out, survivors, at_freeze, waited


def _check_bag(out, at_freeze):
    """Check the bag is closed cleanly and holds every step topic of each step before the freeze."""
    assert (out / 'bag' / 'metadata.yaml').exists()
    steps = _bag_steps(out / 'bag')
    assert set(steps) == set(STEP_TOPICS), steps.keys()
    for topic, got in steps.items():
        assert got == list(range(len(got))), (topic, got[-3:])     # each step once, no gap
        assert len(got) >= at_freeze, (topic, len(got), at_freeze)
    return steps


def test_frozen_clock_stops_the_run(tmp_path):
    code, stderr, stdout, out, survivors, at_freeze, waited = \
        _freeze_and_wait(tmp_path, 'clock')
    assert not survivors, survivors
    assert code == EXIT_FROZEN, stdout + stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]
    assert len(lines) == 1, stderr
    m = re.search(r'clock made no progress for (\d+) s \(state T, stopped\)', lines[0])
    assert m, lines
    # the step timeout plus the margin, not much more (the watch polls every 0.05 s)
    assert STEP_TIMEOUT + MARGIN <= int(m.group(1)) + 1 <= STEP_TIMEOUT + MARGIN + 10, lines
    assert waited < STEP_TIMEOUT + MARGIN + 60, waited
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['exit_code'] == EXIT_FROZEN
    assert 'clock made no progress' in summary['stop_reason']
    _check_bag(out, at_freeze)


def test_frozen_recorder_stops_the_run(tmp_path):
    code, stderr, stdout, out, survivors, at_freeze, _waited = \
        _freeze_and_wait(tmp_path, 'recorder')
    assert not survivors, survivors
    assert code == EXIT_FROZEN, stdout + stderr
    final = [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]
    assert len(final) == 1, stderr
    assert re.search(r'recorder made no progress for \d+ s \(state T, stopped\)', final[0]), \
        final
    # the clock named it too, within its own step timeout
    assert "recorder 'recorder' did not record step" in stderr, stderr
    # the recorder, continued and stopped cleanly, closed its bag up to the freeze
    steps = _check_bag(out, at_freeze)
    recorded = min(len(s) for s in steps.values())
    assert recorded >= STEPS_BEFORE_FREEZE, recorded


def _children_of(pid):
    """Return the pids whose parent is ``pid``, with their command lines."""
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat', 'rb') as f:
                ppid = int(f.read().rsplit(b')', 1)[1].split()[1])
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid:
            found[int(entry)] = cmd
    return found


def test_a_frozen_case_of_compare_fails_with_its_line(tmp_path):
    out = tmp_path / 'compare'
    proc = start_vswt(['compare', '--composed', '--region', '2', '--uncertainty', 'off',
                       '--variant', 'corrected', '--controllers', 'swtc', '--horizon', '600',
                       '--step-timeout', STEP_TIMEOUT, '--retries', '0', '--jobs', '1',
                       '--no-plots', '--out', out])
    child = None
    try:
        deadline = time.monotonic() + 180
        while child is None:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, 'the case did not start stepping'
            files = list(out.glob('**/progress/clock.txt'))
            runs = [p for p, cmd in _children_of(proc.pid).items() if ' run --composed ' in cmd]
            if files and runs and _progress(files[0].parent.parent, 'clock') >= 100:
                child = runs[0]
            time.sleep(0.1)
        os.kill(child, signal.SIGSTOP)
        stdout, stderr = proc.communicate(timeout=STEP_TIMEOUT + 5 + 90)
        survivor = _alive(child)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
        if child is not None and _alive(child):
            os.kill(child, signal.SIGKILL)
    assert not survivor
    assert proc.returncode == 1, stdout + stderr      # a run failed
    cases = list(_records(json.loads((out / 'compare.json').read_text())))
    assert len(cases) == 1, cases
    assert cases[0]['status'] == 'failed', cases[0]
    assert re.search(r'vswt run made no progress for \d+ s \(state T, stopped\); killed',
                     cases[0]['reason']), cases[0]['reason']


def _records(data):
    """Yield every dict in ``data`` (nested) that holds a case's ``status`` and ``reason``."""
    if isinstance(data, dict):
        if 'status' in data and 'reason' in data:
            yield data
            return
        data = list(data.values())
    if isinstance(data, list):
        for item in data:
            yield from _records(item)

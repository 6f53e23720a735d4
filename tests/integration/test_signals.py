"""Stop signals and parent death: no process outlives its run, the bag stays readable.

SIGTERM and SIGHUP to ``vswt run`` stop it like Ctrl-C (exit 128 + N, one line, bag closed
cleanly); SIGKILL, which no handler sees, still takes every child with it (parent-death
signal) and the recorder still closes its bag. A clock stopped or killed by a signal is a
failed run that names its last step. ``vswt compare`` stops a batch on one signal and marks
what did not finish as interrupted.

Every check for survivors runs before the test's own clean-up (:func:`kill_group` SIGKILLs
the launcher's process group, which its children share, so an orphan would be killed
unseen); the clean-up follows, then the test fails if there were survivors. The check is
run once against a build without the parent-death signal (the test hook
``VSWT_TEST_NO_PDEATHSIG=1`` of :mod:`vswt_bringup.children`) and must report its orphans.
"""

import fcntl
import json
import os
import re
import signal
import tempfile
import time

import pytest
from bag_checks import closed_bag_counts
from helpers import kill_group, scenario_copy, start_vswt

#: Wall seconds the processes of a stopped run may take to be gone.
GONE_WITHIN_S = 10.0
#: Wall seconds a run may take to start stepping on a loaded machine.
START_TIMEOUT_S = 120.0


def _long_scenario(tmp_path):
    return scenario_copy(tmp_path, clock={'horizon': 600.0})


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] != b'Z'
    except OSError:
        return False


def _wait_stepping(out, proc, min_bytes=20_000):
    """pids of the run once its bag holds its first flushed chunk (>= 1 s simulated)."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        mcap = list((out / 'bag').glob('*.mcap')) if (out / 'bag').exists() else []
        if mcap and mcap[0].stat().st_size > min_bytes and (out / 'processes.json').exists():
            return json.loads((out / 'processes.json').read_text())
        time.sleep(0.1)
    pytest.fail(f'the run in {out} did not start stepping within {START_TIMEOUT_S:g} s')


def _survivors(pids, within=GONE_WITHIN_S) -> dict:
    """``{name: pid}`` of the run's processes still alive ``within`` s from now.

    Call it before any clean-up that kills the process group, and assert on its result
    after that clean-up (:func:`_assert_none`).
    """
    deadline = time.monotonic() + within
    while time.monotonic() < deadline and any(_alive(p) for p in pids.values()):
        time.sleep(0.05)
    return {n: p for n, p in pids.items() if _alive(p)}


def _assert_none(survivors, within=GONE_WITHIN_S):
    assert not survivors, f'still alive {within:g} s after the stop: {survivors}'


def _bag_counts(bag_dir):
    """Messages per topic of a cleanly closed bag (:func:`bag_checks.closed_bag_counts`)."""
    return closed_bag_counts(bag_dir)


def _launcher_lines(stderr):
    return [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_stop_signal_to_the_launcher_stops_the_run_cleanly(tmp_path, sig):
    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', _long_scenario(tmp_path), '--out', out,
                       '--no-progress'])
    try:
        pids = _wait_stepping(out, proc)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=90)
        survivors = _survivors(pids)
    finally:
        kill_group(proc)
    assert proc.returncode == 128 + sig, stdout + stderr
    _assert_none(survivors)
    lines = _launcher_lines(stderr)
    assert len(lines) == 1, stderr
    match = re.search(rf'stopped by {sig.name}; the run stopped after step (\d+) ', lines[0])
    assert match, lines
    last = int(match.group(1))
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['exit_code'] == 128 + sig
    assert summary['status'].startswith('FAILED') and 'completed' not in summary['status']
    assert summary['stopped_after_step'] == last
    assert summary['steps_expected'] == 60_000
    # closed cleanly: metadata written, and every completed step is in the bag
    counts = _bag_counts(out / 'bag')
    assert counts['/clock'] >= last + 1 > 0
    assert counts['/command'] >= last + 1
    assert counts['/truth/plant_state'] >= last + 1


def test_a_sighup_ignored_at_start_stays_ignored_like_nohup(tmp_path):
    """Under ``nohup`` a hang-up does not stop the run; SIGTERM still does."""
    def nohup():
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', _long_scenario(tmp_path), '--out', out,
                       '--no-progress'], preexec_fn=nohup)
    try:
        pids = _wait_stepping(out, proc)
        proc.send_signal(signal.SIGHUP)
        time.sleep(2.0)
        assert proc.poll() is None, proc.communicate()
        assert all(_alive(p) for p in pids.values()), pids
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=90)
        survivors = _survivors(pids)
    finally:
        kill_group(proc)
    assert proc.returncode == 128 + signal.SIGTERM, stdout + stderr
    assert 'stopped by SIGTERM' in stderr and 'SIGHUP' not in stderr
    _assert_none(survivors)


def _domain_lock_free(domain: int) -> bool:
    path = os.path.join(tempfile.gettempdir(), 'vswt-domains', f'{domain}.lock')
    with open(path, 'w') as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        fcntl.flock(handle, fcntl.LOCK_UN)
        return True


def test_sigkill_to_the_launcher_takes_every_child_with_it(tmp_path):
    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', _long_scenario(tmp_path), '--out', out,
                       '--no-progress'])
    try:
        pids = _wait_stepping(out, proc)
        with open(f'/proc/{pids["clock"]}/environ', 'rb') as f:
            env = dict(i.split(b'=', 1) for i in f.read().split(b'\0') if b'=' in i)
        domain = int(env[b'ROS_DOMAIN_ID'])
        assert not _domain_lock_free(domain)           # held while the run steps
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        # the domain is never free while a process of the run is alive
        deadline = time.monotonic() + GONE_WITHIN_S
        while time.monotonic() < deadline:
            if _domain_lock_free(domain):
                alive = {n: p for n, p in pids.items() if _alive(p)}
                assert not alive, f'domain {domain} released while {alive} still run'
                break
            time.sleep(0.02)
        else:
            pytest.fail(f'domain {domain} still locked {GONE_WITHIN_S:g} s after the kill')
        survivors = _survivors(pids)
    finally:
        kill_group(proc)
    assert proc.returncode == -signal.SIGKILL
    _assert_none(survivors)
    # the recorder got SIGTERM from the kernel and closed its bag
    counts = _bag_counts(out / 'bag')
    assert counts['/clock'] > 0
    assert counts['/command'] >= counts['/clock'] - 1


def test_the_orphan_check_reports_the_children_of_a_build_without_parent_death_signal(
        tmp_path):
    """The check above, against a launcher whose children do not die with it.

    ``VSWT_TEST_NO_PDEATHSIG=1`` (a test hook of :mod:`vswt_bringup.children`) leaves the
    parent-death signal out; SIGKILL to the launcher then leaves every node running, and
    :func:`_survivors` must name each of them before the clean-up kills them.
    """
    from helpers import ros_env
    env = ros_env()
    env['VSWT_TEST_NO_PDEATHSIG'] = '1'
    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', _long_scenario(tmp_path), '--out', out,
                       '--no-progress'], env=env)
    try:
        pids = _wait_stepping(out, proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        survivors = _survivors(pids, within=2.0)
    finally:
        kill_group(proc)                      # the orphans share the launcher's group
    assert survivors == pids, f'the check missed orphans: {pids} ran, it saw {survivors}'
    with pytest.raises(AssertionError, match='still alive'):
        _assert_none(survivors)
    assert not _survivors(pids), 'the clean-up left an orphan'


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_clock_stopped_by_a_signal_is_a_failed_run_naming_its_last_step(tmp_path, sig):
    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', _long_scenario(tmp_path), '--out', out,
                       '--no-progress', '--json'])
    try:
        pids = _wait_stepping(out, proc)
        os.kill(pids['clock'], sig)
        stdout, stderr = proc.communicate(timeout=90)
        survivors = _survivors(pids)
    finally:
        kill_group(proc)
    assert proc.returncode == 128 + sig, stderr
    _assert_none(survivors)
    what = 'stopped' if sig == signal.SIGTERM else 'killed'
    lines = _launcher_lines(stderr)
    assert len(lines) == 1, stderr
    match = re.search(rf'clock {what} by {sig.name}; the run stopped after step (\d+) ',
                      lines[0])
    assert match, lines
    last = int(match.group(1))
    summary = json.loads(stdout[stdout.index('{'):])
    assert summary['exit_code'] == 128 + sig
    assert summary['status'] != 'completed' and summary['status'].startswith('FAILED')
    assert summary['stopped_after_step'] == last
    assert summary['steps_completed'] == last + 1 < summary['steps_expected']
    counts = _bag_counts(out / 'bag')
    assert counts['/clock'] >= last + 1
    assert counts['/command'] >= last + 1


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_compare_stops_its_batch_on_one_signal(tmp_path, sig):
    """Two runs in flight, one queued: one signal stops both, the third never starts."""
    out = tmp_path / 'cmp'
    proc = start_vswt(['compare', '--region', '2', '--uncertainty', 'off', '--variant',
                       'corrected', '--controllers', 'swtc,qft,smc', '--horizon', '600',
                       '--jobs', '2', '--no-plots', '--out', out])
    try:
        runs = out / 'runs'
        deadline = time.monotonic() + START_TIMEOUT_S
        started = []
        while time.monotonic() < deadline and len(started) < 2:
            assert proc.poll() is None, proc.communicate()
            started = sorted(runs.glob('*/processes.json')) if runs.exists() else []
            time.sleep(0.1)
        assert len(started) == 2, 'two runs did not start'
        pids = {}
        for path in started:
            pids.update({f'{path.parent.name}/{k}': v
                         for k, v in _wait_stepping(path.parent, proc).items()})
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=150)
        survivors = _survivors(pids)
    finally:
        kill_group(proc)
    assert proc.returncode == 128 + sig, stdout + stderr
    _assert_none(survivors)
    report = json.loads((out / 'compare.json').read_text())
    statuses = {r['controller']: r['status'] for r in report['runs']}
    assert statuses == {'swtc': 'interrupted', 'qft': 'interrupted', 'smc': 'interrupted'}
    assert len(list((out / 'runs').glob('*/processes.json'))) == 2   # the third never ran
    assert f'stopped by {sig.name}' in stderr
    assert 'interrupted' in stderr
    for path in started:                       # each bag closed cleanly and readable
        counts = _bag_counts(path.parent / 'bag')
        assert counts['/clock'] > 0
        assert counts['/command'] >= counts['/clock'] - 1

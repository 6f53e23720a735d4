"""The chaos test's smoke: a seeded fault passes, and its checks catch what they must.

``tools/chaos.py`` (``make chaos N=100``) hits running graphs with random signals and
checks each run against docs/reliability.md. Here: one fault of a fixed seed, which must
pass (``make chaos`` runs the hundred), and one fault against a launcher built without the
parent-death signal (``VSWT_TEST_NO_PDEATHSIG=1``), whose orphans the driver must report as
a failure; and the rule for a frozen launcher: its run goes on without it.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from bag_checks import closed_bag_counts
from helpers import ROOT, ros_env, scenario_copy, start_vswt

#: The smoke's sequence: fault seed SEED * 1000.
SEED = 57


def _chaos(args, env=None, timeout=900):
    proc = subprocess.run([sys.executable, str(ROOT / 'tools' / 'chaos.py'), *map(str, args)],
                          cwd=ROOT, env=env or ros_env(), capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=timeout)
    return proc


def _plans(seeds):
    sys.path.insert(0, str(ROOT / 'tools'))
    try:
        import chaos
    finally:
        sys.path.pop(0)
    return [chaos.plan_fault(s, 6.0) for s in seeds]


def test_plans_are_reproducible_and_cover_every_target_kind():
    seeds = range(SEED * 1000, SEED * 1000 + 40)
    first, again = _plans(seeds), _plans(seeds)
    assert first == again
    assert {p.kind for p in first} == {'node', 'clock', 'recorder', 'launcher'}
    assert {p.signal for p in first} == {'SIGKILL', 'SIGTERM', 'SIGSTOP'}
    assert all(0.0 <= p.delay_s <= 6.0 for p in first)


def test_a_seeded_fault_passes(tmp_path):
    out = tmp_path / 'chaos.json'
    proc = _chaos(['-n', 1, '--seed', SEED, '--out', tmp_path / 'runs', '--json', out])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    outcomes = json.loads(out.read_text())
    assert [o['plan']['seed'] for o in outcomes] == [SEED * 1000]
    assert all(not o['failures'] for o in outcomes), outcomes
    assert all(o['exit_code'] is not None for o in outcomes), outcomes
    table = proc.stdout[proc.stdout.index('target'):]
    assert re.search(r'^all\s+1\s+1$', table, re.M), table


def test_the_driver_reports_orphans_of_a_launcher_without_parent_death_signal(tmp_path):
    env = ros_env()
    env['VSWT_TEST_NO_PDEATHSIG'] = '1'
    out = tmp_path / 'chaos.json'
    proc = _chaos(['-n', 1, '--seed', SEED, '--targets', 'launcher', '--signals', 'SIGKILL',
                   '--horizon', 600, '--delay-max', 0,
                   '--graphs', 'region2-swtc', '--out', tmp_path / 'runs', '--json', out],
                  env=env)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    (outcome,) = json.loads(out.read_text())
    assert outcome['plan']['target'] == 'launcher'
    left = [f for f in outcome['failures'] if f.startswith('left running:')]
    assert left, outcome['failures']
    for name in ('vswt-clock', 'vswt-plant', 'vswt-recorder'):
        assert name in left[0], left
    assert str(SEED * 1000) in proc.stdout[proc.stdout.index('target'):]


def test_a_run_that_fails_before_its_first_step_is_a_failure_not_a_crash(tmp_path):
    """A step timeout too short for step 0 ends the run before any fault (seed 1086)."""
    out = tmp_path / 'chaos.json'
    proc = _chaos(['-n', 1, '--seed', SEED, '--graphs', 'region2-swtc', '--step-timeout',
                   0.001, '--out', tmp_path / 'runs', '--json', out])
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr, proc.stderr
    (outcome,) = json.loads(out.read_text())
    assert outcome['phase'] == 'no fault', outcome
    assert outcome['failures'][0].startswith(
        'the run ended by itself before its first step (exit code 4)'), outcome['failures']


@pytest.mark.parametrize('args, text', [
    (['-n', 0], '-n 0: give at least 1 fault'),
    (['--targets', 'disk'], '--targets: unknown disk'),
    (['--horizon', '-1'], '--horizon -1.0: give a positive'),
])
def test_bad_arguments_are_one_line(args, text):
    proc = _chaos(args, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert text in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_frozen_launcher_misses_nothing_once_continued(tmp_path):
    """SIGSTOP of ``vswt run`` freezes only itself (docs/reliability.md, a frozen launcher).

    Its children run the graph to the horizon and end; continued, the launcher reaps them
    and reports the run as it ended: completed, every step in the bag.
    """
    out = tmp_path / 'run'
    proc = start_vswt(['run', '--scenario', scenario_copy(tmp_path, clock={'horizon': 4.0}),
                       '--out', out, '--no-progress'])
    try:
        deadline = time.monotonic() + 120
        while not ((out / 'processes.json').exists()
                   and (out / 'progress' / 'clock.txt').exists()
                   and int((out / 'progress' / 'clock.txt').read_text() or -1) >= 1):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        pids = json.loads((out / 'processes.json').read_text())
        os.kill(proc.pid, signal.SIGSTOP)
        deadline = time.monotonic() + 120
        while any(_alive(p) for p in pids.values()):
            assert time.monotonic() < deadline, 'the children did not end without the launcher'
            time.sleep(0.1)
        assert proc.poll() is None              # stopped: it has not reported anything
        assert not (out / 'summary.json').exists()
        os.kill(proc.pid, signal.SIGCONT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, stdout + stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'completed'
    assert summary['steps_completed'] == summary['steps_expected'] == 400
    assert closed_bag_counts(out / 'bag')['/clock'] == 400


def _alive(pid):
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] not in (b'Z', b'X')
    except OSError:
        return False

"""The processes of a run (vswt_bringup.supervisor): started, watched, stopped in order."""

import os
import sys
import time

import pytest

from vswt_bringup.supervisor import Supervisor, ended, exit_text, stop_processes

SLEEPER = [sys.executable, '-c', 'import time, sys; print("up", flush=True); time.sleep(60)']
#: Writes the time it got SIGINT to FILE, then exits 130 (as a node stopped by SIGINT).
TIMED = [sys.executable, '-c',
         'import signal, sys, time\n'
         'def end(*_):\n'
         '    open(sys.argv[1], "w").write(repr(time.monotonic_ns()))\n'
         '    sys.exit(130)\n'
         'signal.signal(signal.SIGINT, end)\n'
         'print("up", flush=True)\n'
         'time.sleep(60)\n']


def test_exit_texts_name_how_a_process_ended():
    assert exit_text(-9) == 'died (killed by SIGKILL)'
    assert exit_text(130) == 'stopped by SIGINT'
    assert exit_text(3) == 'exited with code 3 during the run'
    assert ended(0) == 'exited with code 0'


def test_start_watch_and_stop(tmp_path):
    sup = Supervisor(str(tmp_path), dict(os.environ))
    sup.start('node', [], SLEEPER)
    assert sup.exited() is None
    sup.start('quitter', ['-c', 'print("bad parameter"); raise SystemExit(2)'],
              [sys.executable])
    deadline = time.monotonic() + 30
    while sup.procs['quitter'].poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    line = sup.exited()
    assert line == (f"node 'quitter' exited with code 2 during the run: bad parameter "
                    f"(log: {tmp_path / 'quitter.log'})")
    sup.write_pids(str(tmp_path / 'pids.json'))
    assert set(__import__('json').loads((tmp_path / 'pids.json').read_text())) == {
        'node', 'quitter'}
    sup.stop(grace=5.0)
    assert all(p.poll() is not None for p in sup.procs.values())


def test_the_clock_is_stopped_before_the_others(tmp_path):
    sup = Supervisor(str(tmp_path), dict(os.environ))
    for name in ('node', 'clock'):
        sup.start(name, [str(tmp_path / f'{name}.stopped')], TIMED)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not all(
            'up' in (tmp_path / f'{n}.log').read_text() for n in ('node', 'clock')):
        time.sleep(0.05)                       # both have their SIGINT handler in place
    sup.stop(grace=5.0)
    clock_ns = int((tmp_path / 'clock.stopped').read_text())
    node_ns = int((tmp_path / 'node.stopped').read_text())
    assert clock_ns < node_ns
    assert sup.procs['clock'].returncode == 130


def test_stop_processes_ends_a_process_that_ignores_sigint(tmp_path):
    import subprocess
    p = subprocess.Popen([sys.executable, '-c', 'import signal, time\n'
                          'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
                          'print("up", flush=True)\ntime.sleep(60)\n'],
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == 'up'      # its SIGINT handler is in place
    stop_processes({'stubborn': p}, grace=0.5)
    p.stdout.close()
    assert p.returncode == -15                 # SIGTERM after the ignored SIGINT


def test_a_command_that_cannot_start_is_one_line(tmp_path):
    from vswt_common.config import ConfigError
    sup = Supervisor(str(tmp_path), dict(os.environ))
    with pytest.raises(ConfigError, match='cannot start /no/such/program'):
        sup.start('controller', [], ['/no/such/program'])

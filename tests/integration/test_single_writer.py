"""A stray writer cannot steer the turbine: a second publisher of a loop topic stops the run.

A second plain-rclpy SWTC node (``examples/swtc_controller.py``) on the domain of a running
``vswt run --controller swtc`` is a second writer of ``/command``: the plant stops the run
through the fault path, with one line naming both writers, exit code 3. The same for a
second plant on ``/rotor_speed``, as the controller sees it, and for a composed run.
"""

import json
import os
import signal
import subprocess
import time

import pytest
from helpers import BIN, ROOT, ros_env, scenario_copy, start_vswt

EXIT_FAULT = 3
STEPS_BEFORE = 100

#: (run flags, stray command, topic, the node that reads it, the run's writer, the stray)
CASES = {
    'command': ([], [str(ROOT / 'examples' / 'swtc_controller.py'), '--ros-args',
                     '--params-file', str(ROOT / 'config' / 'turbine.yaml')],
                '/command', 'plant', '/swtc', '/swtc_example'),
    'command-composed': (['--composed'], [str(ROOT / 'examples' / 'swtc_controller.py'),
                                          '--ros-args', '--params-file',
                                          str(ROOT / 'config' / 'turbine.yaml')],
                         '/command', 'plant', '/swtc', '/swtc_example'),
    'rotor_speed': ([], [str(ROOT / 'tests' / 'integration' / 'stray_writer.py'),
                         '--topic', '/rotor_speed', '--name', 'plant_stray'],
                    '/rotor_speed', 'swtc', '/plant', '/plant_stray'),
}


def _progress(out):
    try:
        return int((out / 'progress' / 'clock.txt').read_text())
    except (OSError, ValueError):
        return -1


def _alive(pid):
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] != b'Z'
    except OSError:
        return False


@pytest.mark.parametrize('case', sorted(CASES))
def test_a_second_writer_stops_the_run(tmp_path, case):
    from vswt_bringup.launch import DomainReservation
    flags, stray_cmd, topic, reader, ours, theirs = CASES[case]
    scenario = scenario_copy(tmp_path, clock={'horizon': 600.0, 'step_timeout': 20.0})
    out = tmp_path / 'run'
    domain = DomainReservation()         # a free domain, named to the run and the stray
    stray = None
    try:
        proc = start_vswt(['run', '--scenario', scenario, '--controller', 'swtc', *flags,
                           '--domain-id', domain.domain_id, '--out', out, '--no-progress'])
        try:
            deadline = time.monotonic() + 180
            while _progress(out) < STEPS_BEFORE:
                assert proc.poll() is None, proc.communicate()
                assert time.monotonic() < deadline, 'the run did not start stepping'
                time.sleep(0.1)
            stray = subprocess.Popen([str(BIN / 'python'), *stray_cmd], cwd=ROOT,
                                     env=ros_env(domain.domain_id), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
            stdout, stderr = proc.communicate(timeout=90)
            pids = {}
            if (out / 'processes.json').exists():
                pids = json.loads((out / 'processes.json').read_text())
            survivors = {n: p for n, p in pids.items() if _alive(p)}
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
    finally:
        if stray is not None:
            if stray.poll() is None:
                stray.send_signal(signal.SIGTERM)
            try:
                stray.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                stray.kill()
                stray.communicate()
        domain.release()
    assert not survivors, survivors
    assert proc.returncode == EXIT_FAULT, stdout + stderr
    clock = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(clock) == 1, stderr
    line = clock[0]
    assert f'by {reader}: {topic} has 2 writers, nodes ' in line, line
    assert f"'{ours}'" in line and f"'{theirs}'" in line, line
    assert f'ROS_DOMAIN_ID {domain.domain_id}' in line, line
    summary = json.loads((out / 'summary.json').read_text())
    assert f'{topic} has 2 writers' in summary['stop_reason'], summary
    assert summary['stopped_after_step'] >= STEPS_BEFORE - 1, summary

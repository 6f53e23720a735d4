"""Bring your own controller: the examples/ node (plain rclpy) in place of vswt's SWTC.

``vswt run --controller-cmd CMD`` starts it as the run's controller process; ``vswt run
--controller external`` starts the rest and waits for it, started by hand. The contract
is docs/writing-a-controller.md: one ``/command`` stamped ``t_k`` per ``/rotor_speed``
stamped ``t_k``, rclpy's default QoS.
"""

import json
import re
import signal
import subprocess
import sys
import time

import pytest
from bag_checks import closed_bag_counts
from helpers import ROOT, kill_group, ros_env, run_cli, scenario_copy, start_vswt

#: The complete SWTC controller of examples/ (eq. 84), nothing of vswt_common in it.
EXAMPLE = ROOT / 'examples' / 'swtc_controller.py'

#: Its node name (what the clock names when it stops publishing).
EXAMPLE_NODE = 'swtc_example'

#: Steps of the comparison runs (2 s at 0.01 s).
N_STEPS = 200

#: Wall-time bound of one short run [s]: discovery of five processes, the steps, the stop.
RUN_TIMEOUT = 180.0

#: Step timeout of the run whose controller is killed [wall s].
STEP_TIMEOUT = 10.0


def _messages(bag_dir, topic):
    """Return ``[(stamp ns, message)]`` of ``topic``, in recorded order."""
    from rosbags.highlevel import AnyReader
    out = []
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, log_ns, raw in reader.messages(connections=conns):
            out.append((log_ns, reader.deserialize(raw, conn.msgtype), bytes(raw)))
    return out


def _commands(bag_dir):
    return [(t, m.pitch_ref_deg, m.generator_torque_ref) for t, m, _ in
            _messages(bag_dir, '/command')]


def test_example_is_plain_rclpy_and_short():
    text = EXAMPLE.read_text()
    assert 'vswt_common' not in text and 'vswt_controller' not in text
    imports = {ln.split()[1] for ln in text.splitlines() if ln.startswith(('import ', 'from '))}
    assert imports <= {'math', 'rclpy', 'rclpy.executors', 'rclpy.node', 'vswt_interfaces.msg'}
    assert len(text.splitlines()) <= 70


def test_controller_cmd_gives_the_bag_of_vswt_swtc(tmp_path):
    scenario = scenario_copy(tmp_path, clock={'horizon': N_STEPS * 0.01})
    ours = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'swtc', '--no-progress'],
                   timeout=RUN_TIMEOUT)
    assert ours.returncode == 0, ours.stderr
    theirs = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'example',
                      '--no-progress', '--controller-cmd', f'{sys.executable} {EXAMPLE}',
                      '--controller-name', 'example'], timeout=RUN_TIMEOUT)
    assert theirs.returncode == 0, theirs.stderr
    assert 'with example: completed' in theirs.stdout
    summary = json.loads((tmp_path / 'example' / 'summary.json').read_text())
    assert summary['controller'] == 'example' and summary['steps_completed'] == N_STEPS
    a, b = _commands(tmp_path / 'swtc' / 'bag'), _commands(tmp_path / 'example' / 'bag')
    assert len(a) == N_STEPS and a == b
    assert {m.controller for _t, m, _r in _messages(tmp_path / 'example' / 'bag',
                                                    '/command')} == {EXAMPLE_NODE}
    speeds = [[raw for _t, _m, raw in _messages(tmp_path / run / 'bag', '/rotor_speed')]
              for run in ('swtc', 'example')]
    assert len(speeds[0]) == N_STEPS and speeds[0] == speeds[1]
    # the controller process got the run's parameter files and its own log
    assert (tmp_path / 'example' / 'logs' / 'controller.log').exists()


def _start_external(tmp_path, horizon, step_timeout=20.0):
    """Start ``vswt run --controller external`` and the example by hand on one domain."""
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    scenario = scenario_copy(tmp_path, clock={'horizon': horizon, 'step_timeout': step_timeout})
    out = tmp_path / 'run'
    launcher = start_vswt(['run', '--scenario', scenario, '--out', out, '--no-progress',
                           '--controller', 'external', '--domain-id', reservation.domain_id],
                          env=env)
    controller = subprocess.Popen(
        [sys.executable, str(EXAMPLE), '--ros-args', '--params-file',
         str(ROOT / 'config' / 'turbine.yaml'), '--params-file', str(scenario)],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    return reservation, launcher, controller, out


def test_external_controller_started_by_hand_completes(tmp_path):
    reservation, launcher, controller, out = _start_external(tmp_path, N_STEPS * 0.01)
    try:
        stdout, stderr = launcher.communicate(timeout=RUN_TIMEOUT)
        log, _ = controller.communicate(timeout=30)        # it ends with the run
    finally:
        for p in (controller, launcher):
            if p.poll() is None:
                kill_group(p)
        reservation.release()
    assert launcher.returncode == 0, stdout + stderr
    assert 'waiting up to' in stderr and 'publishing /command' in stderr
    assert controller.returncode == 0, log
    commands = _messages(out / 'bag', '/command')
    assert [t for t, _m, _r in commands] == [k * 10_000_000 for k in range(N_STEPS)]
    assert {m.controller for _t, m, _r in commands} == {EXAMPLE_NODE}


def test_killed_external_controller_is_named_and_the_bag_is_readable(tmp_path):
    reservation, launcher, controller, out = _start_external(tmp_path, 600.0, STEP_TIMEOUT)
    try:
        deadline = time.monotonic() + RUN_TIMEOUT
        while time.monotonic() < deadline:
            assert launcher.poll() is None, launcher.communicate()
            mcap = list((out / 'bag').glob('*.mcap')) if (out / 'bag').exists() else []
            if mcap and mcap[0].stat().st_size > 20_000:
                break
            time.sleep(0.2)
        else:
            pytest.fail('the run did not start stepping')
        controller.send_signal(signal.SIGKILL)
        stdout, stderr = launcher.communicate(timeout=STEP_TIMEOUT + 60)
    finally:
        for p in (controller, launcher):
            if p.poll() is None:
                kill_group(p)
        reservation.release()
    assert launcher.returncode == 4, stdout + stderr
    line = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(line) == 1, stderr
    match = re.match(rf"vswt-clock: node\(s\) '{EXAMPLE_NODE}' did not finish step (\d+) "
                     rf"\(t = [0-9.]+ s\) within {STEP_TIMEOUT:g} s; last completed step: "
                     rf"(\d+); (no node publishes /command any more \(it was "
                     rf"'{EXAMPLE_NODE}'\)|no /command \(published by '{EXAMPLE_NODE}'\))",
                     line[0])
    assert match, line
    step, last = int(match.group(1)), int(match.group(2))
    assert step == last + 1 and last > 10
    # the bag is closed and readable, and holds every command up to the last completed step
    commands = _messages(out / 'bag', '/command')
    assert [t for t, _m, _r in commands][:last + 1] == [k * 10_000_000 for k in range(last + 1)]
    assert len(commands) == last + 1
    assert closed_bag_counts(out / 'bag')['/command'] == last + 1


def test_controller_cmd_that_cannot_start_is_one_line(tmp_path):
    scenario = scenario_copy(tmp_path, clock={'horizon': 0.1})
    proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'r', '--no-progress',
                    '--controller-cmd', str(tmp_path / 'no-such-program')], timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'no-such-program' in lines[0], proc.stderr


def test_compare_gives_the_users_controller_a_column(tmp_path):
    """``vswt compare --controller-cmd mine=CMD``: the example beside SWTC, the same law."""
    out = tmp_path / 'cmp'
    proc = run_cli(['compare', '--region', '2', '--uncertainty', 'off', '--variant',
                    'corrected', '--controllers', 'swtc,mine', '--horizon', 2.0, '--jobs', '2',
                    '--no-plots', '--out', out, '--controller-cmd',
                    f'mine={sys.executable} {EXAMPLE}'], timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    runs = {r['controller']: r for r in json.loads((out / 'compare.json').read_text())['runs']}
    assert set(runs) == {'swtc', 'mine'}
    assert runs['mine']['status'] == 'completed', runs['mine']
    assert runs['mine']['metrics']['rms_tracking_error'] == \
        runs['swtc']['metrics']['rms_tracking_error']
    # the printed per-run table gives the user's column its own RMS error, SWTC's
    rms = f"{runs['mine']['metrics']['rms_tracking_error']:.4f}"
    rows = [re.split(r'[\s|]+', ln.strip()) for ln in proc.stdout.splitlines()]
    mine = [r for r in rows if 'mine' in r or 'MINE' in r]
    assert any(rms in r for r in mine), (rms, proc.stdout)

"""Numerical and actuator faults stop the run with the reason, recorded in the bag.

Each fault is provoked through a real graph (separate processes, the recorder, the
clock): the plant checks every command it receives (finite, inside the actuator limits)
and the state after each step (finite, rotor speed between ``min_rotor_speed`` and
``max_rotor_speed``), and stops the run with a FAULT acknowledgement naming the step.
"""

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from helpers import BIN, ROOT, ros_env, run_cli

#: Exit code of ``vswt run`` (and of the clock) when a node stopped the run with a fault.
EXIT_FAULT = 3

#: The controller made for these tests (see its module docstring).
ROGUE = Path(__file__).resolve().parent / 'rogue_controller.py'

#: Wall-time bound of one short faulted run [s]: discovery, a few steps, a clean stop.
RUN_TIMEOUT = 120.0


def _fault_acks(bag_dir):
    from rosbags.highlevel import AnyReader
    faults = []
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == '/vswt/events']
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if msg.kind == 2:
                faults.append(msg)
    return faults


def _open_loop_plant_fault(tmp_path, name, torque_offset, plant, wind_speed, horizon=None,
                           run_args=()):
    """Run Region II open loop (constant torque, pitch 0) at a constant wind.

    With the given plant parameters; returns (the clock's one error line, the FAULT acks of the
    bag).
    """
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['vswt']['ros__parameters']['controller'] = 'openloop'
    data['openloop'] = {'ros__parameters': {'torque.amplitude': 0.0, 'pitch.amplitude': 0.0,
                                            'torque.offset': torque_offset}}
    data['plant']['ros__parameters'].update(plant)
    data['wind'] = {'ros__parameters': {'profile': 'constant', 'constant.speed': wind_speed}}
    if horizon is not None:
        data['clock']['ros__parameters']['horizon'] = horizon
    scenario = tmp_path / f'{name}.yaml'
    scenario.write_text(yaml.safe_dump(data))
    proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'run', '--no-progress',
                    *run_args])
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(line) == 1, proc.stderr
    return line[0], _fault_acks(tmp_path / 'run' / 'bag')


def test_overspeed_is_a_recorded_fault(tmp_path):
    line, faults = _open_loop_plant_fault(
        tmp_path, 'overspeed', 0.0,
        {'max_rotor_speed': 1.27, 'initial_state': [1.26, 122.22] + [0.0] * 6}, 11.0)
    assert 'rotor overspeed' in line and 'max_rotor_speed' in line
    assert len(faults) == 1 and faults[0].node == 'plant'
    assert 'overspeed' in faults[0].error


def test_stall_is_a_recorded_fault(tmp_path):
    """A generator torque the wind cannot carry stops the rotor.

    The plant stops the run before omega_r leaves the model (below min_rotor_speed).
    """
    line, faults = _open_loop_plant_fault(
        tmp_path, 'stall', 71000.0,
        {'min_rotor_speed': 0.25, 'initial_state': [0.3, 29.1] + [0.0] * 6}, 4.0, horizon=5.0)
    assert 'rotor stalled' in line and 'min_rotor_speed' in line
    assert len(faults) == 1 and faults[0].node == 'plant' and 'stalled' in faults[0].error


def _step_messages(bag_dir, topic, period_ns=10_000_000):
    """Return the messages of one topic of a bag, by step; fails on two messages of one step.

    Parameters
    ----------
    bag_dir : path
        The run's bag directory.
    topic : str
        Topic name.
    period_ns : int, optional
        Control period [ns]; the step is the log time (the header stamp) over it.

    Returns
    -------
    dict
        ``{step: deserialized message}``.
    """
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, log_ns, raw in reader.messages(connections=conns):
            assert log_ns % period_ns == 0, (topic, log_ns)
            assert log_ns // period_ns not in out, (topic, log_ns)
            out[log_ns // period_ns] = reader.deserialize(raw, conn.msgtype)
    return out


def _one_line(stderr, prefix):
    """Return the one line of ``stderr`` that starts with ``prefix`` (fails on none or more)."""
    lines = [ln for ln in stderr.splitlines() if ln.startswith(prefix)]
    assert len(lines) == 1, stderr
    return lines[0]


def test_non_finite_state_is_a_recorded_fault(tmp_path):
    """A gust of 1e6 m/s from t = 0.055 s on (the wind schema bounds speeds from below only).

    The plant measures step 6 (t = 0.06 s, the first step of the gust) from a finite state, SWTC
    answers with a finite command, and the integration over step 6 leaves no finite state (the
    aerodynamic power grows as v^3).
    """
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['wind'] = {'ros__parameters': {'profile': 'step', 'step.initial_speed': 7.0,
                                        'step.final_speed': 1.0e6, 'step.step_time': 0.055}}
    data['clock']['ros__parameters']['horizon'] = 1.0
    scenario = tmp_path / 'gust.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / 'run'
    proc = run_cli(['run', '--scenario', scenario, '--out', out, '--no-progress'],
                   timeout=RUN_TIMEOUT)
    assert proc.returncode == EXIT_FAULT, proc.stdout + proc.stderr
    assert 'Traceback' not in proc.stderr
    line = _one_line(proc.stderr, 'vswt-clock:')
    assert line.startswith('vswt-clock: run stopped at step 6 (t = 0.060 s) by plant: '
                           'plant: state is not finite after step 6 (t = 0.060 s): ['), line
    assert 'nan' in line
    assert 'the run stopped after step 5 (t = 0.050 s)' in _one_line(proc.stderr, 'vswt run:')
    faults = _fault_acks(out / 'bag')
    assert [(f.node, f.step) for f in faults] == [('plant', 6)]
    assert 'state is not finite after step 6' in faults[0].error
    # the bag holds the fault step: its wind (the gust), the finite state the plant
    # measured, and the finite command it integrated. The clock sees /command of step 6
    # when the plant does, so it may have started step 7 (/clock, /wind) before the fault
    # reached it; nothing the plant would publish after the fault exists.
    wind = _step_messages(out / 'bag', '/wind')
    assert sorted(wind) in (list(range(7)), list(range(8)))
    assert [wind[k].wind_speed for k in range(7)] == [7.0] * 6 + [1.0e6]
    truth = _step_messages(out / 'bag', '/truth/plant_state')
    assert sorted(truth) == list(range(7))
    assert math.isfinite(truth[6].rotor_speed) and truth[6].wind_speed == 1.0e6
    command = _step_messages(out / 'bag', '/command')
    assert sorted(command) == list(range(7))
    assert command[6].controller == 'swtc'
    assert math.isfinite(command[6].generator_torque_ref)


def _run_with_rogue(tmp_path, torque, from_step, horizon=5.0):
    """Run Region II with the rogue controller in place of SWTC.

    ``vswt run --only`` starts the rest of the graph on a reserved domain, the test starts
    the rogue controller on it; both end with the run.

    Parameters
    ----------
    tmp_path : Path
        Directory of the run (``run/``).
    torque : float
        Generator torque reference the rogue controller sends from ``from_step`` on.
    from_step : int
        First step of that torque (0 N m before it).
    horizon : float, optional
        Simulated seconds.

    Returns
    -------
    tuple
        The launcher's exit code, its stderr and the run directory.
    """
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    out = tmp_path / 'run'
    cmd = [str(BIN / 'vswt'), 'run', '--out', str(out), '--no-progress', '--horizon',
           str(horizon), '--domain-id', str(reservation.domain_id),
           '--only', 'wind,plant,recorder,clock']
    rogue_cmd = [sys.executable, str(ROGUE), '--torque', repr(torque), '--from-step',
                 str(from_step), '--ros-args',
                 '--params-file', str(ROOT / 'config' / 'turbine.yaml'),
                 '--params-file', str(ROOT / 'config' / 'scenarios' / 'region2.yaml')]
    launcher = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    rogue = subprocess.Popen(rogue_cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        _stdout, stderr = launcher.communicate(timeout=RUN_TIMEOUT)
        rogue_log, _ = rogue.communicate(timeout=RUN_TIMEOUT)   # it ends with the run
    finally:
        for p in (rogue, launcher):
            if p.poll() is None:
                p.kill()
                p.wait()
        reservation.release()
    assert rogue.returncode == 0, rogue_log
    return launcher.returncode, stderr, out


def test_non_finite_command_is_a_recorded_fault(tmp_path):
    """Five sane steps, then a NaN torque.

    The plant stops the run at step 5, before it integrates anything with it, and the bag holds that
    command.
    """
    code, stderr, out = _run_with_rogue(tmp_path, float('nan'), from_step=5)
    assert code == EXIT_FAULT, stderr
    assert 'Traceback' not in stderr
    line = _one_line(stderr, 'vswt-clock:')
    assert line == ("vswt-clock: run stopped at step 5 (t = 0.050 s) by plant: plant: the "
                    "command of step 5 (t = 0.050 s) from 'rogue' is not finite: "
                    "pitch_ref_deg = 0.0, generator_torque_ref = nan"), line
    assert 'the run stopped after step 4 (t = 0.040 s)' in _one_line(stderr, 'vswt run:')
    faults = _fault_acks(out / 'bag')
    assert [(f.node, f.step) for f in faults] == [('plant', 5)]
    command = _step_messages(out / 'bag', '/command')
    assert sorted(command) == list(range(6))
    assert [c.generator_torque_ref for c in (command[k] for k in range(5))] == [0.0] * 5
    assert math.isnan(command[5].generator_torque_ref) and command[5].controller == 'rogue'
    # the plant measured step 5 (it had integrated step 4), and no step after it
    assert sorted(_step_messages(out / 'bag', '/rotor_speed')) == list(range(6))


def test_command_outside_limits_is_a_fault(tmp_path):
    """A controller that ignores the limits is stopped at its first command.

    The rogue one, 14 times the torque limit from step 0 on.
    """
    code, stderr, out = _run_with_rogue(tmp_path, 1.0e6, from_step=0)
    assert code == EXIT_FAULT, stderr
    line = _one_line(stderr, 'vswt-clock:')
    assert line.startswith("vswt-clock: run stopped at step 0 (t = 0.000 s) by plant: plant: "
                           "the command of step 0 (t = 0.000 s) from 'rogue' is outside the "
                           "actuator limits"), line
    assert 'generator_torque_ref = 1e+06' in line
    faults = _fault_acks(out / 'bag')
    assert [(f.node, f.step) for f in faults] == [('plant', 0)]




@pytest.mark.parametrize('graph', ['distributed', 'composed'])
def test_overspeed_in_the_integration_of_the_last_step_is_seen(tmp_path, graph):
    """The plant integrates the last command after the clock has all of the last step's data.

    The overspeed limit is set between the rotor speed of the last recorded step and the one
    the plant reaches by integrating its command (computed with the plant's own integrator),
    so the only fault is the one of the very last integration: the run ends with it named,
    and the bag holds every step and the fault.
    """
    from vswt_common.turbine import load_turbine_parameters
    from vswt_plant.integrate import PlantSimulator
    from vswt_plant.model import TurbineModel
    n_steps, period, wind = 30, 0.01, 11.0
    initial = [1.26, 122.22] + [0.0] * 6
    sim = PlantSimulator(TurbineModel(load_turbine_parameters()), initial, substeps=4)
    speeds = [initial[0]]
    for _ in range(n_steps):
        speeds.append(float(sim.advance([0.0, 0.0], wind, period, saturate=False)[0]))
    assert speeds[-1] > max(speeds[:-1])                    # accelerating without torque
    limit = 0.5 * (max(speeds[:-1]) + speeds[-1])
    line, faults = _open_loop_plant_fault(
        tmp_path, 'last_step', 0.0, {'max_rotor_speed': limit, 'initial_state': initial},
        wind, horizon=n_steps * period, run_args=['--composed'] if graph == 'composed' else [])
    last = n_steps - 1
    assert f'run stopped at step {last} ' in line and 'rotor overspeed' in line, line
    assert len(faults) == 1 and faults[0].node == 'plant' and faults[0].step == last
    bag = tmp_path / 'run' / 'bag'
    for topic in ('/rotor_speed', '/command', '/truth/plant_state'):
        assert sorted(_step_messages(bag, topic)) == list(range(n_steps)), topic

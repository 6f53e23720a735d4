"""Numerical and actuator faults stop the run with the reason, recorded in the bag."""

import os
import subprocess
import sys
import threading

import pytest
import yaml

from conftest import BIN, ROOT, ros_env, run_cli


def _fault_acks(bag_dir):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    faults = []
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == '/vswt/step_ack']
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if msg.kind == 2:
                faults.append(msg)
    return faults


def _open_loop_plant_fault(tmp_path, name, torque_offset, plant, wind_speed, horizon=None):
    """Run Region II open loop (constant torque, pitch 0) at a constant wind with the given
    plant parameters; returns (the clock's one error line, the FAULT acks of the bag)."""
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
    proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'run', '--no-progress'])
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
    """A generator torque the wind cannot carry stops the rotor: the plant stops the run
    before omega_r leaves the model (below min_rotor_speed)."""
    line, faults = _open_loop_plant_fault(
        tmp_path, 'stall', 71000.0,
        {'min_rotor_speed': 0.25, 'initial_state': [0.3, 29.1] + [0.0] * 6}, 4.0, horizon=5.0)
    assert 'rotor stalled' in line and 'min_rotor_speed' in line
    assert len(faults) == 1 and faults[0].node == 'plant' and 'stalled' in faults[0].error


def test_command_outside_limits_is_a_fault(tmp_path):
    """A controller that ignores the limits (here: one made by the test) is stopped."""
    sys.path.insert(0, str(ROOT / 'src' / 'vswt_bringup'))
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    out = tmp_path / 'run'
    cmd = [str(BIN / 'vswt'), 'run', '--out', str(out), '--no-progress', '--horizon', '5',
           '--domain-id', str(reservation.domain_id), '--only', 'wind,plant,recorder,clock']
    launcher = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    rogue = subprocess.Popen([sys.executable, '-c', ROGUE_CONTROLLER], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        stdout, stderr = launcher.communicate(timeout=120)
    finally:
        rogue.kill()
        launcher.kill()
        reservation.release()
    assert launcher.returncode == 3, stdout + stderr
    line = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(line) == 1 and 'outside the actuator limits' in line[0], stderr
    assert 'generator_torque_ref = 1e+06' in line[0]
    faults = _fault_acks(out / 'bag')
    assert len(faults) == 1 and faults[0].node == 'plant'


ROGUE_CONTROLLER = r'''
import rclpy
from rclpy.node import Node
from vswt_common import topics
from vswt_interfaces.msg import Command, RotorSpeed, StepAck

rclpy.init()
node = Node('swtc')
qos = topics.step_qos()
cmd_pub = node.create_publisher(Command, topics.COMMAND, qos)
ack_pub = node.create_publisher(StepAck, topics.STEP_ACK, qos)
ready_pub = node.create_publisher(StepAck, topics.READY, topics.ready_qos())
started = False

def on_speed(msg):
    global started
    started = True
    cmd = Command()
    cmd.header = msg.header
    cmd.generator_torque_ref = 1.0e6      # 14 times the torque limit
    cmd.controller = 'rogue'
    cmd_pub.publish(cmd)
    ack = StepAck()
    ack.header = msg.header
    ack.kind = StepAck.STEP_DONE
    ack.step = (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) // 10_000_000
    ack.node = 'swtc'
    ack.topics = [topics.COMMAND]
    ack.counts = [1]
    ack_pub.publish(ack)

sub = node.create_subscription(RotorSpeed, topics.ROTOR_SPEED, on_speed, qos)

def announce():
    if not started and sub.get_publisher_count() > 0:
        ready = StepAck()
        ready.kind = StepAck.READY
        ready.node = 'swtc'
        ready_pub.publish(ready)

node.create_timer(0.2, announce)
rclpy.spin(node)
'''

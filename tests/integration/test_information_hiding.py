"""No observer or controller may read ground truth: inspect the live graph."""

import os
import subprocess
import sys
import time

import pytest

from conftest import BIN, ROOT, ros_env
from vswt_common import schemas

#: every observer and controller node there is (all the launcher knows)
CONTROL_SIDE = list(schemas.OBSERVERS) + list(schemas.CONTROLLERS)
assert {'smo', 'nfdo', 'swtc', 'qft', 'pi', 'qsmc', 'smc', 'openloop', 'rosco'} <= \
    set(CONTROL_SIDE)
CONTROL_TOPICS = {'/rotor_speed', '/wind', '/command', '/state_estimate', '/disturbance_estimate'}


@pytest.fixture
def live_graph(tmp_path):
    sys.path.insert(0, str(ROOT / 'src' / 'vswt_bringup'))
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    args = ['--ros-args', '--params-file', str(ROOT / 'config' / 'turbine.yaml'),
            '--params-file', str(ROOT / 'config' / 'scenarios' / 'region2.yaml')]
    extra = {'pi': ['-p', 'region:=3']}          # the PI law is Region III only
    procs = [subprocess.Popen([str(BIN / f'vswt-{name}')] + args + extra.get(name, []), env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name in ['wind', 'plant'] + CONTROL_SIDE]
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    import rclpy
    rclpy.init()
    node = rclpy.create_node('graph_probe')
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=10)
        reservation.release()


def _wait_for_nodes(probe, names, timeout=90.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        present = {n for n, _ns in probe.get_node_names_and_namespaces()}
        if set(names) <= present:
            # subscriptions of a node are discovered shortly after the node itself
            import rclpy
            rclpy.spin_once(probe, timeout_sec=0.5)
            return
        import rclpy
        rclpy.spin_once(probe, timeout_sec=0.2)
    pytest.fail(f'nodes {names} not discovered within {timeout} s')


def test_control_side_never_subscribes_to_truth(live_graph):
    probe = live_graph
    _wait_for_nodes(probe, ['wind', 'plant'] + CONTROL_SIDE)
    deadline = time.monotonic() + 10
    plant_pubs = []
    while time.monotonic() < deadline and '/truth/plant_state' not in plant_pubs:
        plant_pubs = [t for t, _ in probe.get_publisher_names_and_types_by_node('plant', '/')]
        time.sleep(0.2)
    # the check can see ground truth where it is: the plant publishes it ...
    assert '/truth/plant_state' in plant_pubs
    for name in CONTROL_SIDE:
        subs = [t for t, _ in probe.get_subscriber_names_and_types_by_node(name, '/')]
        assert CONTROL_TOPICS & set(subs), (name, subs)
        # ... and no controller or observer reads it
        assert not [t for t in subs if t.startswith('/truth/')], (name, subs)

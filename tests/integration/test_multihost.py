"""The graph split over two hosts: two network namespaces joined by a veth pair.

The test makes its own test hosts (``ip netns`` + veth, addresses only between them) and
keeps discovery off multicast: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST inside each host,
ROS_STATIC_PEERS pointing at the other one. The split run's bag must equal the bag of the
same scenario run on one host, payload for payload.
"""

import os
import shutil
import subprocess
import uuid

import pytest
import yaml
from helpers import BIN, ROOT, STEP_TOPICS, kill_group, payloads, require, ros_env, run_cli

SUBNET = '10.200.0.{}'


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


@pytest.fixture
def two_hosts():
    if shutil.which('ip') is None:
        require('multi-host test needs iproute2 (`ip`): apt-get install iproute2')
    tag = uuid.uuid4().hex[:6]
    hosts = [f'vswt_{tag}_a', f'vswt_{tag}_b']
    probe = _ip('netns', 'add', hosts[0], check=False)
    if probe.returncode != 0:
        require(f'multi-host test needs the right to create network namespaces '
                    f'(run as root): {probe.stderr.strip()}')
    try:
        _ip('netns', 'add', hosts[1])
        veth = [f'va{tag}', f'vb{tag}']
        _ip('link', 'add', veth[0], 'type', 'veth', 'peer', 'name', veth[1])
        for i, (host, dev) in enumerate(zip(hosts, veth, strict=False)):
            _ip('link', 'set', dev, 'netns', host)
            _ip('-n', host, 'addr', 'add', SUBNET.format(i + 1) + '/24', 'dev', dev)
            _ip('-n', host, 'link', 'set', dev, 'up')
            _ip('-n', host, 'link', 'set', 'lo', 'up')
        yield hosts
    finally:
        for host in hosts:
            _ip('netns', 'del', host, check=False)


def _scenario(tmp_path):
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = 1.0
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_split_run_equals_single_host_run(tmp_path, two_hosts):
    scenario = _scenario(tmp_path)
    single = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'single', '--no-progress'])
    assert single.returncode == 0, single.stderr

    domain = 200 + os.getpid() % 30           # explicit: both halves join the same domain
    halves = {0: 'wind,plant', 1: 'swtc,recorder,clock'}
    procs = []
    for i, only in halves.items():
        env = ros_env()
        env['ROS_STATIC_PEERS'] = SUBNET.format(2 - i)     # the other host
        cmd = ['ip', 'netns', 'exec', two_hosts[i], str(BIN / 'vswt'), 'run', '--scenario',
               str(scenario), '--out', str(tmp_path / f'host{i}'), '--only', only,
               '--domain-id', str(domain), '--no-progress']
        procs.append(subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True,
                                      start_new_session=True))
    outputs = []
    try:
        for p in procs:
            outputs.append(p.communicate(timeout=180))
    finally:
        for p in procs:
            if p.poll() is None:
                kill_group(p)
    for p, (out, err) in zip(procs, outputs, strict=False):
        assert p.returncode == 0, out + err

    expected = payloads(tmp_path / 'single' / 'bag')
    split = payloads(tmp_path / 'host1' / 'bag')
    for topic in STEP_TOPICS:
        assert len(split[topic]) == 100
        assert split[topic] == expected[topic], topic

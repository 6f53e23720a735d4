"""Parallel runs never cross-talk, and no process the launcher starts looks past loopback."""

import json
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import yaml
from helpers import ROOT, STEP_TOPICS, kill_group, payloads, ros_env, run_cli, start_vswt


def _scenario(tmp_path, horizon=1.0):
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = horizon
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_parallel_runs_equal_a_run_alone(tmp_path):
    scenario = _scenario(tmp_path)

    def run(name):
        proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / name, '--no-progress',
                        '--json'])
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    alone = run('alone')
    with ThreadPoolExecutor(2) as pool:
        both = list(pool.map(run, ['p1', 'p2']))
    domains = {s['domain_id'] for s in both}
    assert len(domains) == 2                   # each parallel run had its own domain
    reference = payloads(tmp_path / 'alone' / 'bag')
    for name in ('p1', 'p2'):
        got = payloads(tmp_path / name / 'bag')
        for topic in STEP_TOPICS:
            assert got[topic] == reference[topic], (name, topic)
    assert alone['metrics']['rms_tracking_error'] == both[0]['metrics']['rms_tracking_error']


def test_launched_processes_keep_discovery_on_loopback(tmp_path):
    scenario = _scenario(tmp_path, horizon=600.0)
    out = tmp_path / 'run'
    env = ros_env()
    env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)    # the launcher must set it itself
    env['ROS_LOCALHOST_ONLY'] = '0'
    proc = start_vswt(['run', '--scenario', scenario, '--out', out, '--no-progress'], env=env,
                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (out / 'processes.json').exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = json.loads((out / 'processes.json').read_text())
        assert set(pids) == {'wind', 'plant', 'swtc', 'recorder', 'clock'}
        for name, pid in pids.items():
            with open(f'/proc/{pid}/environ', 'rb') as f:
                environ = dict(item.split(b'=', 1) for item in f.read().split(b'\0')
                               if b'=' in item)
            assert environ[b'ROS_AUTOMATIC_DISCOVERY_RANGE'] == b'LOCALHOST', name
            assert int(environ[b'ROS_DOMAIN_ID']) != 0, name
            assert b'ROS_LOCALHOST_ONLY' not in environ, name
    finally:
        proc.terminate()              # a stop signal: the launcher stops every process
        try:
            assert proc.wait(timeout=60) == 128 + signal.SIGTERM
        finally:
            kill_group(proc)

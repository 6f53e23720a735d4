"""The live Foxglove view and real-time pacing of ``vswt run`` (--live, --realtime)."""

import importlib.util
import json
import os
import socket
import subprocess
import sys
import time

import pytest

from conftest import BIN, ROOT, assert_one_line_error, kill_group, ros_env, run_cli, start_vswt

pytestmark = pytest.mark.integration
pytest.importorskip('foxglove')
pytest.importorskip('websockets')

STEP_TOPICS = ('/clock', '/wind', '/truth/wind', '/rotor_speed', '/command', '/truth/plant_state')
TIMING = '/vswt/step_timing'


def _client_module():
    spec = importlib.util.spec_from_file_location(
        'foxglove_ws_client', ROOT / 'tests' / 'unit' / 'foxglove_ws_client.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['foxglove_ws_client'] = module      # its dataclasses look themselves up
    spec.loader.exec_module(module)
    return module


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def payloads(bag_dir):
    from mcap.reader import make_reader
    out = {}
    with open(next(bag_dir.glob('*.mcap')), 'rb') as f:
        for _s, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, bytes(message.data)))
    return out


def test_a_paced_run_records_what_an_unpaced_run_records(tmp_path):
    common = ['run', '--horizon', '1.5', '--no-progress']
    fast = run_cli(common + ['--out', tmp_path / 'fast'])
    paced = run_cli(common + ['--realtime', '2', '--out', tmp_path / 'paced'])
    assert fast.returncode == 0, fast.stderr
    assert paced.returncode == 0, paced.stderr
    a, b = payloads(tmp_path / 'fast' / 'bag'), payloads(tmp_path / 'paced' / 'bag')
    for topic in STEP_TOPICS:
        assert len(a[topic]) == 150 and a[topic] == b[topic], topic   # bit for bit
    assert TIMING not in a and len(b[TIMING]) == 150           # every step's timing, recorded
    summary = json.loads((tmp_path / 'paced' / 'summary.json').read_text())
    rt = summary['realtime']
    assert rt['steps'] == 150 and rt['factor'] == 2.0
    # 1.5 s simulated at factor 2 lasts at least 0.75 s of wall time, so never faster than 2
    assert 0.5 < rt['achieved_factor'] <= 2.0 + 1e-3
    assert 0.0 <= rt['lateness_p50_ms'] <= rt['lateness_p99_ms'] <= rt['lateness_max_ms']
    assert 0 <= rt['overruns'] <= 150
    assert 'real time: factor 2 asked' in paced.stdout and 'lateness p50' in paced.stdout
    assert 'realtime' not in json.loads((tmp_path / 'fast' / 'summary.json').read_text())
    report = run_cli(['report', tmp_path / 'paced', '--out', tmp_path / 'report'])
    assert report.returncode == 0, report.stderr
    assert (tmp_path / 'report' / 'lateness.png').stat().st_size > 1000
    assert not (tmp_path / 'fast-report').exists()


def test_rt_priority_puts_every_node_under_sched_fifo(tmp_path):
    """--rt-priority: the clock reports the policy the kernel gave it; the data is unchanged."""
    from vswt_bringup.pacing import check_rt_priority
    try:
        check_rt_priority(10)
    except ValueError as exc:
        pytest.skip(str(exc))
    common = ['run', '--horizon', '1', '--no-progress']
    plain = run_cli(common + ['--out', tmp_path / 'plain'])
    rt = run_cli(common + ['--realtime', '4', '--rt-priority', '10', '--out', tmp_path / 'rt'])
    assert plain.returncode == 0, plain.stderr
    assert rt.returncode == 0, rt.stderr
    summary = json.loads((tmp_path / 'rt' / 'summary.json').read_text())
    assert summary['rt_priority'] == 10 and summary['clock_scheduling'] == 'SCHED_FIFO 10'
    assert 'every node under SCHED_FIFO priority 10' in rt.stdout
    a, b = payloads(tmp_path / 'plain' / 'bag'), payloads(tmp_path / 'rt' / 'bag')
    for topic in STEP_TOPICS:
        assert len(a[topic]) == 100 and a[topic] == b[topic], topic


def test_an_independent_client_sees_the_bags_values_during_a_distributed_run(tmp_path):
    client_mod = _client_module()
    port = free_port()
    proc = start_vswt(['run', '--horizon', '4', '--realtime', '1', '--live', '--live-port',
                       port, '--live-rate', '20', '--no-progress', '--json',
                       '--out', tmp_path / 'run'])
    client = client_mod.FoxgloveClient(f'ws://127.0.0.1:{port}', ['/rotor_speed', '/command'],
                                       connect_timeout=120).start()
    try:
        stdout, stderr = proc.communicate(timeout=240)
    except BaseException:
        kill_group(proc)
        raise
    finally:
        time.sleep(0.2)
        got = client.stop()
    assert proc.returncode == 0, stderr
    assert got.error is None, repr(got.error)
    assert got.subprotocol in ('foxglove.sdk.v1', 'foxglove.websocket.v1')
    assert {'/rotor_speed', '/command', '/wind', '/live/rotor_speed_ref'} <= set(got.channels)
    bag = payloads(tmp_path / 'run' / 'bag')
    for topic in ('/rotor_speed', '/command'):
        received = got.messages.get(topic, [])
        assert len(received) >= 10, (f'{topic}: only {len(received)} messages reached the '
                                     f'client; channels {sorted(got.channels)}; live {stdout}')
        recorded = dict(bag[topic])
        for stamp, data in received:
            assert recorded[stamp] == data, f'{topic} at {stamp}: not the recorded bytes'
        stamps = [t for t, _ in received]
        assert all(b - a >= 50_000_000 for a, b in zip(stamps, stamps[1:])), 'not decimated'
    # decoded with the advertised schema, the values are the bag's
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(next((tmp_path / 'run' / 'bag').glob('*.mcap')), 'rb') as f:
        bag_values = {m.log_time: msg.rotor_speed for _s, _c, m, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=['/rotor_speed'])}
    for stamp, msg in got.decoded('/rotor_speed'):
        assert msg.rotor_speed == bag_values[stamp]
    assert got.times and max(got.times) <= 4_000_000_000
    live = json.loads(stdout)['live']
    assert live['streamed'] >= 20 and live['decimated'] > live['streamed']


@pytest.mark.parametrize('args, text', [
    (['--realtime', '-1'], '--realtime -1 is out of range'),
    (['--realtime', 'fast'], "--realtime 'fast' is not a number"),
    (['--live', '--live-rate', '0'], '--live-rate 0 is out of range'),
    (['--rt-priority', '50'], '--rt-priority needs --realtime'),
    (['--realtime', '--rt-priority', '0'], '--rt-priority 0 is out of range'),
])
def test_bad_options_are_one_line_and_start_nothing(tmp_path, args, text):
    out = tmp_path / 'never'
    r = run_cli(['run', '--horizon', '1', '--out', out] + args, timeout=60)
    assert_one_line_error(r, text, out)


def test_a_taken_port_is_one_line_and_starts_nothing(tmp_path):
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        out = tmp_path / 'never'
        r = run_cli(['run', '--horizon', '1', '--live', '--live-port', port, '--out', out],
                    timeout=60)
    assert r.returncode == 2 and f'127.0.0.1:{port} is already in use' in r.stderr, r.stderr
    assert not out.exists()


def test_live_without_the_sdk_is_one_line(tmp_path):
    # a foxglove package that cannot be imported, ahead of the real one on the path
    shadow = tmp_path / 'shadow' / 'foxglove'
    shadow.mkdir(parents=True)
    (shadow / '__init__.py').write_text('raise ImportError("no foxglove here")\n')
    env = ros_env()
    env['PYTHONPATH'] = str(shadow.parent) + os.pathsep + env.get('PYTHONPATH', '')
    out = tmp_path / 'never'
    r = subprocess.run([str(BIN / 'vswt'), 'run', '--horizon', '1', '--live', '--out', str(out)],
                       env=env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'needs the foxglove-sdk package' in r.stderr, r.stderr
    assert not out.exists()


def test_replay_live_streams_the_bags_bytes(tmp_path):
    made = run_cli(['run', '--horizon', '2', '--no-progress', '--out', tmp_path / 'run'])
    assert made.returncode == 0, made.stderr
    client_mod = _client_module()
    port = free_port()
    proc = start_vswt(['replay', tmp_path / 'run', '--rate', '1', '--live', '--live-port', port,
                       '--live-rate', '20', '--no-progress', '--domain-id', '0',
                       '--topics', '/rotor_speed', '/wind'])
    client = client_mod.FoxgloveClient(f'ws://127.0.0.1:{port}', ['/rotor_speed'],
                                       connect_timeout=60).start()
    try:
        _out, stderr = proc.communicate(timeout=120)
    except BaseException:
        kill_group(proc)
        raise
    finally:
        got = client.stop()
    assert proc.returncode == 0, stderr
    assert 'live view' in stderr and 'messages streamed' in stderr
    recorded = dict(payloads(tmp_path / 'run' / 'bag')['/rotor_speed'])
    received = got.messages.get('/rotor_speed', [])
    assert len(received) >= 10, f'{len(received)} messages; channels {sorted(got.channels)}'
    assert all(recorded[t] == data for t, data in received)
    assert set(got.channels) == {'/rotor_speed', '/wind'}

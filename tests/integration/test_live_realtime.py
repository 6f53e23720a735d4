"""The live Foxglove view and real-time pacing of ``vswt run`` (--live, --realtime)."""

import importlib.util
import json
import os
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers import BIN, ROOT, assert_one_line_error, kill_group, ros_env, run_cli, start_vswt
from ros_graph import Arrivals, probe_node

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


#: Real-time factor of the paced run: 1.5 s simulated take at least 1.49 s of wall time
#: between its first and last /clock, several times what the graph needs unpaced (about
#: 600 steps/s here, 0.25 s), so a pacer that does not wait falls far short of it.
PACED_FACTOR = 1.0

#: Slack of the wall span seen by a probe [s]: the first /clock may reach it later than
#: the last by up to this (delivery between two processes takes ~0.1-0.3 ms here; tens of
#: ms under load), far below the second or more a pacer that does not wait would lose.
ARRIVAL_SLACK_S = 0.1


def _timing_records(bag_dir):
    """Return lateness [ms], duration [ms] and overrun flag of every step, from the bag."""
    import vswt_bag as bag
    rows = sorted((m.step, m.lateness_ms, m.duration_ms, m.overrun)
                  for _t, _ns, m in bag.iter_decoded(bag_dir, topics=[TIMING]))
    steps, late, duration, overrun = (np.array(c) for c in zip(*rows, strict=False))
    return steps, late, duration, overrun


#: Stamp spacing of what ``--live-rate 20`` streams [ns].
LIVE_SPACING_NS = 50_000_000


#: Decimated samples at the very end a client may miss: the run's end closes the server
#: while the last sample can still be on its way (the view never holds the loop up).
END_SAMPLES_MAY_MISS = 1


def _assert_every_kept_stamp_from_the_first(stamps, last_ns, topic, context=''):
    """Assert the client got every decimated stamp (0, 50 ms, ...) from its first to the end.

    An order and a count instead of a wall-time window: when the client's subscription
    took effect depends on the machine's load, what it gets after that does not. The
    stream must reach the end of the run but for :data:`END_SAMPLES_MAY_MISS` samples.
    """
    assert stamps, f'{topic}: no message reached the client; {context}'
    kept = list(range(0, last_ns + 1, LIVE_SPACING_NS))
    assert stamps[0] in kept and stamps[-1] in kept, f'{topic}: stamps off the grid {stamps}'
    expected = kept[kept.index(stamps[0]):kept.index(stamps[-1]) + 1]
    assert stamps == expected, f'{topic}: got stamps {stamps}, not every 50 ms'
    assert kept.index(stamps[-1]) >= len(kept) - 1 - END_SAMPLES_MAY_MISS, (
        f'{topic}: the stream stopped at {stamps[-1] * 1e-9:g} s of {kept[-1] * 1e-9:g} s')


def test_a_paced_run_records_what_an_unpaced_run_records(tmp_path):
    """The same bytes as an unpaced run; a wall time no shorter than horizon / factor.

    The wall time is measured outside the run: a probe node of this process timestamps
    every /clock it receives (:class:`ros_graph.Arrivals`); the figures of summary.json
    must be the ones the recorded /vswt/step_timing gives.
    """
    from rosgraph_msgs.msg import Clock

    from vswt_bringup.launch import DomainReservation
    from vswt_common import topics
    common = ['run', '--horizon', '1.5', '--no-progress']
    fast = run_cli(common + ['--out', tmp_path / 'fast'])
    assert fast.returncode == 0, fast.stderr
    reservation = DomainReservation()
    try:
        with probe_node(reservation.domain_id, 'pace_probe') as probe:
            arrivals = Arrivals(probe, Clock, '/clock', topics.input_qos()).start()
            proc = start_vswt(common + ['--realtime', PACED_FACTOR, '--domain-id',
                                        reservation.domain_id, '--out', tmp_path / 'paced'],
                              env=ros_env(reservation.domain_id))
            try:
                stdout, stderr = proc.communicate(timeout=240)
            finally:
                kill_group(proc)
            samples = arrivals.stop()
    finally:
        reservation.release()
    assert proc.returncode == 0, stderr
    a, b = payloads(tmp_path / 'fast' / 'bag'), payloads(tmp_path / 'paced' / 'bag')
    for topic in STEP_TOPICS:
        assert len(a[topic]) == 150 and a[topic] == b[topic], topic   # bit for bit
    assert TIMING not in a and len(b[TIMING]) == 150           # every step's timing, recorded
    # wall time: the /clock messages the probe saw span at least their sim time / factor
    assert len(samples) >= 2, f'the probe received {len(samples)} /clock messages'
    samples.sort()
    (sim_first, wall_first), (sim_last, wall_last) = samples[0], samples[-1]
    asked_s = (sim_last - sim_first) * 1e-9 / PACED_FACTOR
    took_s = (wall_last - wall_first) * 1e-9
    assert took_s >= asked_s - ARRIVAL_SLACK_S, \
        f'/clock t = {sim_first * 1e-9:g} .. {sim_last * 1e-9:g} s came within {took_s:.3f} s ' \
        f'of wall time, less than {asked_s:.3f} s / factor {PACED_FACTOR:g}: the pacer did not wait'
    # the summary's figures are the recorded timings' (not a bound that holds by construction)
    summary = json.loads((tmp_path / 'paced' / 'summary.json').read_text())
    rt = summary['realtime']
    steps, late, duration, overrun = _timing_records(tmp_path / 'paced' / 'bag')
    assert steps.tolist() == list(range(150))
    assert rt['steps'] == 150 and rt['factor'] == PACED_FACTOR
    assert late.min() >= 0.0, f'step {int(np.argmin(late))} started before its deadline'
    p50, p99 = np.percentile(late, [50, 99])
    assert rt['lateness_p50_ms'] == pytest.approx(p50, rel=1e-9, abs=1e-9)
    assert rt['lateness_p99_ms'] == pytest.approx(p99, rel=1e-9, abs=1e-9)
    assert rt['lateness_max_ms'] == pytest.approx(late.max(), rel=1e-9, abs=1e-9)
    assert rt['overruns'] == int(overrun.sum())
    period_ms = 10.0 / PACED_FACTOR
    wall_ms = max(149 * period_ms + late[-1] + duration[-1], 150 * period_ms)
    assert rt['achieved_factor'] == pytest.approx(150 * 10.0 / wall_ms, rel=1e-6)
    assert (f"real time: factor {PACED_FACTOR:g} asked, {rt['achieved_factor']:.4f} achieved; "
            '150 steps') in stdout, stdout
    assert f"lateness p50 {rt['lateness_p50_ms']:.3f} ms" in stdout, stdout
    assert 'realtime' not in json.loads((tmp_path / 'fast' / 'summary.json').read_text())
    report = run_cli(['report', tmp_path / 'paced', '--out', tmp_path / 'report'])
    assert report.returncode == 0, report.stderr
    assert (tmp_path / 'report' / 'lateness.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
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
        recorded = dict(bag[topic])
        for stamp, data in received:
            assert recorded[stamp] == data, f'{topic} at {stamp}: not the recorded bytes'
        _assert_every_kept_stamp_from_the_first([t for t, _ in received], max(recorded),
                                                topic, f'channels {sorted(got.channels)}; '
                                                f'live {stdout}')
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
    # every message streamed to the client arrived (a count, not a wall-time window), but
    # for the end samples the run's end may cut off, each of which the server counted
    missed_at_end = 0
    for topic in ('/rotor_speed', '/command'):
        kept = list(range(0, max(dict(bag[topic])) + 1, LIVE_SPACING_NS))
        missed_at_end += len(kept) - 1 - kept.index(got.messages[topic][-1][0])
    received = sum(len(got.messages.get(t, [])) for t in ('/rotor_speed', '/command'))
    assert live['streamed'] - received == missed_at_end, (live, received, missed_at_end)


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
    assert all(recorded[t] == data for t, data in received)
    _assert_every_kept_stamp_from_the_first([t for t, _ in received], max(recorded),
                                            '/rotor_speed', f'channels {sorted(got.channels)}')
    assert set(got.channels) == {'/rotor_speed', '/wind'}

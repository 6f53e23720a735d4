"""The backbone end to end: distributed graph, lockstep, bag, determinism, summary."""

import json

import numpy as np
import pytest
from helpers import ROOT, STEP_TOPICS, payloads, run_cli

N_STEPS = 150          # 1.5 s at 0.01 s
#: What a run records besides the step topics: its end, and rclpy's own topics.
RUN_TOPICS = {'/vswt/run_end', '/rosout', '/parameter_events'}


def _run(tmp_path, scenario, name, *extra):
    out = tmp_path / name
    proc = run_cli(['run', '--scenario', scenario, '--out', out, '--no-progress', *extra])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc


@pytest.fixture(scope='module')
def distributed_run(tmp_path_factory, request):
    tmp = tmp_path_factory.mktemp('distributed')
    import yaml
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = N_STEPS * 0.01
    scenario = tmp / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out, proc = _run(tmp, scenario, 'run_a')
    return tmp, scenario, out, proc


def test_rosbags_reads_every_step(distributed_run):
    from rosbags.highlevel import AnyReader
    _, _, out, _ = distributed_run
    with AnyReader([out / 'bag']) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in STEP_TOPICS.items():
            assert topics.get(topic) == msgtype
        stamps = {t: [] for t in STEP_TOPICS}
        commands = []
        for conn, _t, raw in reader.messages():
            if conn.topic not in STEP_TOPICS:
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if conn.topic == '/clock' else msg.header.stamp
            stamps[conn.topic].append(stamp.sec * 10**9 + stamp.nanosec)
            if conn.topic == '/command':
                commands.append(msg)
    expected = [k * 10_000_000 for k in range(N_STEPS)]
    for topic, got in stamps.items():
        assert got == expected, topic          # every step, once, strictly increasing
    assert all(c.controller == 'swtc' for c in commands)
    assert all(c.pitch_ref_deg == 0.0 for c in commands)   # Region II: pitch held at 0


def test_mcap_ros2_support_decodes_nested_types(distributed_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _, _, out, _ = distributed_run
    (mcap_file,) = (out / 'bag').glob('*.mcap')
    counts = {}
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/truth/plant_state':
                assert len(msg.disturbance) == 8
                assert np.isfinite(msg.rotor_speed) and msg.rotor_speed > 0
    for topic in STEP_TOPICS:
        assert counts[topic] == N_STEPS, topic
    # the data is the acknowledgement: no per-node step messages, no fault events
    assert not any(t.startswith('/vswt/step_ack') or t == '/vswt/ready' for t in counts)
    assert counts.get('/vswt/events', 0) == 0


def test_metadata_matches_mcap(distributed_run):
    import yaml
    _, _, out, _ = distributed_run
    meta = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    by_topic = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    for topic, msgtype in STEP_TOPICS.items():
        assert by_topic[topic]['topic_metadata']['type'] == msgtype
        assert by_topic[topic]['message_count'] == N_STEPS


def test_summary_is_printed_and_written(distributed_run):
    _, _, out, proc = distributed_run
    assert 'RMS(omega_r - omega_ref)' in proc.stdout
    summary = json.loads((out / 'summary.json').read_text())
    m = summary['metrics']
    assert m['steps'] == N_STEPS
    assert np.isfinite(m['rms_tracking_error']) and m['rms_tracking_error'] > 0
    assert summary['steps_per_second'] > 0
    assert summary['exit_code'] == 0


def _same_cdr(x: bytes, y: bytes) -> bool:
    """Equal bytes, allowing only the up-to-3 zero bytes of trailing alignment padding.

    Across processes Fast DDS pads a sample to a multiple of 4 bytes; delivered inside
    one process the same sample comes without that padding. The content bytes must agree
    exactly either way.
    """
    short, long_ = sorted((x, y), key=len)
    tail = long_[len(short):]
    return long_.startswith(short) and len(tail) <= 3 and not any(tail)


def test_runs_are_bit_identical(distributed_run):
    """Two distributed runs and one composed run: the same payloads, message by message."""
    tmp, scenario, out_a, _ = distributed_run
    out_b, _ = _run(tmp, scenario, 'run_b')
    out_c, _ = _run(tmp, scenario, 'run_c', '--composed', '--series', tmp / 'c.npz')
    a, b, c = (payloads(o / 'bag') for o in (out_a, out_b, out_c))
    # --series: the channels the summary was computed from, as the bag gives them
    from vswt_analysis.series import load_series, read_series
    written, decoded = read_series(tmp / 'c.npz'), load_series(out_c / 'bag')
    assert set(written) == set(decoded) and len(decoded['/rotor_speed']) == N_STEPS
    for topic, s in decoded.items():
        w = written[topic]
        assert np.array_equal(w.stamps, s.stamps) and np.array_equal(w.time, s.time)
        assert set(w.values) == set(s.values)
        for name, values in s.values.items():
            assert np.array_equal(w[name], values, equal_nan=True), (topic, name)
    for topic in STEP_TOPICS:
        assert len(a[topic]) == N_STEPS
        assert a[topic] == b[topic], f'{topic}: distributed runs differ'
        assert len(c[topic]) == N_STEPS
        assert all(_same_cdr(x, y) for x, y in zip(a[topic], c[topic], strict=False)), \
            f'{topic}: composed run differs from distributed'
    # no step messages besides the data: the data is the acknowledgement
    for run in (a, b, c):
        assert set(run) <= set(STEP_TOPICS) | RUN_TOPICS, set(run)

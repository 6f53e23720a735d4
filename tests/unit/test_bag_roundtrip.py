"""Tests of vswt_bag: Writing and reading back: rosbags, mcap-ros2-support, metadata.yaml."""

from __future__ import annotations

import pytest
import yaml
from bag_helpers import (
    _rich,
    _stamped,
    _string,
)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vswt_bag import (
    BagWriter,
    QosProfile,
    iter_decoded,
    iter_messages,
    message_definition,
    qos_profiles_yaml,
    read_bag_summary,
)

# ---------------------------------------------------------------------------------------------
# Writing and reading back
# ---------------------------------------------------------------------------------------------

STRING_HASH = 'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18'


def _write_bag(bag_dir, prefix, ts, *, compression='zstd', n=30, **kwargs):
    """Write /chatter (String), /stamped (Stamped), /rich (Rich); returns the written records."""
    qos = qos_profiles_yaml([QosProfile(durability='transient_local', depth=1)])
    written = []
    with BagWriter(bag_dir, compression=compression, chunk_size=1024, **kwargs) as w:
        c_str = w.add_topic(
            '/chatter',
            'std_msgs/msg/String',
            message_definition('std_msgs/msg/String', [prefix]),
            qos,
            STRING_HASH,
        )
        c_st = w.add_topic(
            '/stamped',
            'vswt_test/msg/Stamped',
            message_definition('vswt_test/msg/Stamped', [prefix]),
            qos,
        )
        c_rich = w.add_topic(
            '/rich', 'vswt_test/msg/Rich', message_definition('vswt_test/msg/Rich', [prefix]), qos
        )
        for i in range(n):
            t = 1_700_000_000_000_000_000 + i * 10_000_000
            for topic, cid, data in (
                ('/chatter', c_str, _string(ts, f'hello {i}')),
                ('/stamped', c_st, _stamped(ts, 100 + i, 1000 * i, f'frame{i}', 0.25 * i)),
                ('/rich', c_rich, _rich(ts, i)),
            ):
                w.write(cid if i % 2 else topic, t, data, publish_time_ns=t - 5)
                written.append((topic, t, data))
                t += 1
    return written


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_rosbags_reads_every_topic_and_field(tmp_path, prefix, typestore, compression):
    bag_dir = tmp_path / 'run1'
    n = 30
    written = _write_bag(bag_dir, prefix, typestore, compression=compression, n=n)
    with AnyReader([bag_dir]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: (c.msgtype, c.msgcount) for t, c in conns.items()} == {
            '/chatter': ('std_msgs/msg/String', n),
            '/stamped': ('vswt_test/msg/Stamped', n),
            '/rich': ('vswt_test/msg/Rich', n),
        }
        seen = {'/chatter': [], '/stamped': [], '/rich': []}
        for conn, timestamp, raw in reader.messages():
            seen[conn.topic].append((timestamp, reader.deserialize(raw, conn.msgtype)))
    assert len(seen['/chatter']) == len(seen['/stamped']) == len(seen['/rich']) == n
    for i in range(n):
        assert seen['/chatter'][i][1].data == f'hello {i}'
        st = seen['/stamped'][i][1]
        assert (st.header.stamp.sec, st.header.stamp.nanosec, st.header.frame_id, st.value) == (
            100 + i,
            1000 * i,
            f'frame{i}',
            0.25 * i,
        )
        rich = seen['/rich'][i][1]
        assert rich.short_name == f'n{i}' and rich.flag == bool(i % 2)
        assert list(rich.fixed) == [i, i + 1, i + 2] and list(rich.values) == [1.0, 2.0 * i]
        assert [(d.sec, d.nanosec) for d in rich.durations] == [(i, 1)]
        assert [(x.header.stamp.sec, x.value) for x in rich.items] == [(i, 0.5 * i)] * 2
    assert [ts for ts, _ in seen['/stamped']] == [
        t for topic, t, _ in written if topic == '/stamped'
    ]


def test_mcap_ros2_decodes_every_message_and_iterators_agree(tmp_path, prefix, typestore):
    bag_dir = tmp_path / 'run2'
    written = _write_bag(bag_dir, prefix, typestore, n=20)
    mcap_file = bag_dir / 'run2_0.mcap'
    with open(mcap_file, 'rb') as f:
        decoded = list(
            make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        )
    assert len(decoded) == len(written)
    by_topic = {}
    for d in decoded:
        by_topic.setdefault(d.channel.topic, []).append(d.decoded_message)
    assert [m.data for m in by_topic['/chatter']] == [f'hello {i}' for i in range(20)]
    assert [
        (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.value)
        for m in by_topic['/stamped']
    ] == [(100 + i, 1000 * i, f'frame{i}', 0.25 * i) for i in range(20)]
    assert [(m.header.stamp.sec, list(m.fixed), len(m.items)) for m in by_topic['/rich']] == [
        (i, [i, i + 1, i + 2], 2) for i in range(20)
    ]

    # iter_messages: log-time order, exact bytes and types.
    got = list(iter_messages(bag_dir))
    assert [(t, ts, data) for t, _, ts, data in got] == sorted(written, key=lambda r: r[1])
    types = {t: ty for t, ty, _, _ in got}
    assert types == {
        '/chatter': 'std_msgs/msg/String',
        '/stamped': 'vswt_test/msg/Stamped',
        '/rich': 'vswt_test/msg/Rich',
    }
    assert [ts for _, _, ts, _ in iter_messages(bag_dir, topics='/stamped')] == [
        t for topic, t, _ in written if topic == '/stamped'
    ]

    dec = list(iter_decoded(bag_dir, topics=['/stamped', '/chatter']))
    assert len(dec) == 40
    assert [(m.header.frame_id, m.value) for t, _, m in dec if t == '/stamped'] == [
        (f'frame{i}', 0.25 * i) for i in range(20)
    ]


def test_metadata_yaml_and_mcap_records_follow_rosbag2_jazzy(tmp_path, prefix, typestore):
    bag_dir = tmp_path / 'run3'
    n = 12
    written = _write_bag(bag_dir, prefix, typestore, n=n, custom_data={'case': 'unit'})
    assert sorted(p.name for p in bag_dir.iterdir()) == ['metadata.yaml', 'run3_0.mcap']
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    times = [t for _, t, _ in written]
    start, duration = min(times), max(times) - min(times)
    assert list(info) == [
        'version',
        'storage_identifier',
        'duration',
        'starting_time',
        'message_count',
        'topics_with_message_count',
        'compression_format',
        'compression_mode',
        'relative_file_paths',
        'files',
        'custom_data',
        'ros_distro',
    ]
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['duration'] == {'nanoseconds': duration}
    assert info['starting_time'] == {'nanoseconds_since_epoch': start}
    assert info['message_count'] == 3 * n
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['relative_file_paths'] == ['run3_0.mcap']
    assert info['files'] == [
        {
            'path': 'run3_0.mcap',
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': 3 * n,
        }
    ]
    assert info['custom_data'] == {'case': 'unit'} and info['ros_distro'] == 'jazzy'
    topics = {x['topic_metadata']['name']: x for x in info['topics_with_message_count']}
    assert set(topics) == {'/chatter', '/stamped', '/rich'}

    with open(bag_dir / 'run3_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
        sequences = {}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            sequences.setdefault(channel.topic, []).append(message.sequence)
    assert (
        header.profile == 'ros2' and 'vswt_bag' in header.library and 'mcap' in header.library
    )
    assert {s.name: s.encoding for s in summary.schemas.values()} == {
        'std_msgs/msg/String': 'ros2msg',
        'vswt_test/msg/Stamped': 'ros2msg',
        'vswt_test/msg/Rich': 'ros2msg',
    }
    stamped_schema = next(s for s in summary.schemas.values() if s.name == 'vswt_test/msg/Stamped')
    assert stamped_schema.data.decode() == message_definition('vswt_test/msg/Stamped', [prefix])
    assert summary.statistics.chunk_count > 1
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        tm = topics[channel.topic]['topic_metadata']
        assert topics[channel.topic]['message_count'] == n
        assert tm['type'] == summary.schemas[channel.schema_id].name
        assert tm['serialization_format'] == 'cdr'
        # metadata.yaml holds, as a YAML sequence, exactly the profiles of the channel text.
        assert isinstance(tm['offered_qos_profiles'], list)
        assert tm['offered_qos_profiles'] == yaml.safe_load(
            channel.metadata['offered_qos_profiles']
        )
        assert tm['offered_qos_profiles'][0]['durability'] == 'transient_local'
        if channel.topic == '/chatter':
            assert (
                channel.metadata['topic_type_hash'] == STRING_HASH == tm['type_description_hash']
            )
        else:
            assert 'topic_type_hash' not in channel.metadata and tm['type_description_hash'] == ''
    assert sequences['/chatter'] == list(range(1, n + 1))
    serialized = [r for r in records if r.name == 'rosbag2']
    assert len(serialized) == 1
    assert yaml.safe_load(serialized[0].metadata['serialized_metadata']) == info

    s = read_bag_summary(bag_dir)
    assert (s.truncated, s.message_count, s.start_ns, s.end_ns, s.duration_ns) == (
        False,
        3 * n,
        start,
        max(times),
        duration,
    )
    assert {t: (v.type, v.message_count) for t, v in s.topics.items()} == {
        '/chatter': ('std_msgs/msg/String', n),
        '/stamped': ('vswt_test/msg/Stamped', n),
        '/rich': ('vswt_test/msg/Rich', n),
    }
    assert (s.storage_identifier, s.compression, s.has_metadata_yaml, s.ros_distro, s.notes) == (
        'mcap',
        'zstd',
        True,
        'jazzy',
        [],
    )


def test_empty_bag_is_valid(tmp_path, prefix):
    bag_dir = tmp_path / 'empty'
    with BagWriter(bag_dir) as w:
        w.add_topic(
            '/chatter',
            'std_msgs/msg/String',
            message_definition('std_msgs/msg/String', [prefix]),
            qos_profiles_yaml([QosProfile()]),
        )
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 0 and info['duration'] == {'nanoseconds': 0}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 2**63 - 1}
    with AnyReader([bag_dir]) as reader:
        assert reader.message_count == 0 and [c.topic for c in reader.connections] == ['/chatter']
    s = read_bag_summary(bag_dir)
    assert (s.message_count, s.truncated, s.topics['/chatter'].message_count) == (0, False, 0)

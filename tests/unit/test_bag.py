"""Tests of vswt_bag: rosbag2 (Jazzy, MCAP) bags written and read without ROS.

CDR payloads come from rosbags' type system fed with .msg texts laid out in a temporary
``share/<pkg>/msg`` tree; the bags are read back with rosbags and mcap-ros2-support.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import vswt_bag as bag
from vswt_bag import (
    DURATION_INFINITE_NS,
    BagError,
    BagWriter,
    QosProfile,
    iter_decoded,
    iter_messages,
    message_definition,
    parse_qos_profiles_yaml,
    qos_profile_from_rclpy,
    qos_profiles_yaml,
    read_bag_summary,
)

SEP = '=' * 80 + '\n'

TIME_MSG = """\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"""
DURATION_MSG = """\
# Duration defines a period between two time points.
int32 sec
uint32 nanosec
"""
HEADER_MSG = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""
STRING_MSG = """\
# This was originally provided as an example message.
string data
"""
STAMPED_MSG = """\
# A stamped scalar (test type).
std_msgs/Header header
float64 value
"""
RICH_MSG = """\
# Field forms: constants, arrays, bounded types, same-package types.
# Header stamp (a comment that names a type)
uint8 MODE_A=1
uint8 MODE_B = 2
string GREETING="hi there"
std_msgs/Header header  # trailing comment: geometry_msgs/Point
string<=10 short_name
int32[3] fixed
float64[] values
builtin_interfaces/Duration[<=2] durations
Stamped[] items
bool flag
"""
# ROS 1 style bare Header: ROS 2 tools (rosidl, mcap-ros2-support) read it as the package's own
# Header; message_definition still includes std_msgs/Header (rosbags reads it so).
BARE_HEADER_MSG = """\
Header header
float64 x
"""

MSG_FILES = {
    ('builtin_interfaces', 'Time'): TIME_MSG,
    ('builtin_interfaces', 'Duration'): DURATION_MSG,
    ('std_msgs', 'Header'): HEADER_MSG,
    ('std_msgs', 'String'): STRING_MSG,
    ('vswt_test', 'Stamped'): STAMPED_MSG,
    ('vswt_test', 'Rich'): RICH_MSG,
    ('vswt_test', 'BareHeader'): BARE_HEADER_MSG,
}


@pytest.fixture
def prefix(tmp_path: Path) -> Path:
    root = tmp_path / 'prefix'
    for (pkg, typ), text in MSG_FILES.items():
        d = root / 'share' / pkg / 'msg'
        d.mkdir(parents=True, exist_ok=True)
        (d / f'{typ}.msg').write_text(text)
    return root


@pytest.fixture
def typestore():
    store = get_typestore(Stores.EMPTY)
    types = {}
    for (pkg, typ), text in MSG_FILES.items():
        types.update(get_types_from_msg(text, f'{pkg}/msg/{typ}'))
    store.register(types)
    return store


def _string(ts, text):
    return bytes(
        ts.serialize_cdr(ts.types['std_msgs/msg/String'](data=text), 'std_msgs/msg/String')
    )


def _stamped(ts, sec, nanosec, frame, value):
    t = ts.types
    msg = t['vswt_test/msg/Stamped'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id=frame
        ),
        value=value,
    )
    return bytes(ts.serialize_cdr(msg, 'vswt_test/msg/Stamped'))


def _rich(ts, i):
    t = ts.types
    header = t['std_msgs/msg/Header'](
        stamp=t['builtin_interfaces/msg/Time'](sec=i, nanosec=7), frame_id='rich'
    )
    item = t['vswt_test/msg/Stamped'](header=header, value=0.5 * i)
    msg = t['vswt_test/msg/Rich'](
        header=header,
        short_name=f'n{i}',
        fixed=np.array([i, i + 1, i + 2], dtype=np.int32),
        values=np.array([1.0, 2.0 * i], dtype=np.float64),
        durations=[t['builtin_interfaces/msg/Duration'](sec=i, nanosec=1)],
        items=[item, item],
        flag=bool(i % 2),
    )
    return bytes(ts.serialize_cdr(msg, 'vswt_test/msg/Rich'))


# ---------------------------------------------------------------------------------------------
# message_definition
# ---------------------------------------------------------------------------------------------


def test_message_definition_of_a_nested_type_is_the_rosbag2_concatenation(prefix):
    expected = (
        STAMPED_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
    )
    assert message_definition('vswt_test/msg/Stamped', [prefix]) == expected
    assert message_definition('vswt_test/Stamped', str(prefix)) == expected


def test_message_definition_follows_every_field_form_once_in_sorted_depth_first_order(prefix):
    # Rich's dependencies sorted: builtin_interfaces/Duration, std_msgs/Header,
    # vswt_test/Stamped (same package); Header brings Time; Stamped's Header is already there.
    expected = (
        RICH_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Duration\n'
        + DURATION_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
        + '\n'
        + SEP
        + 'MSG: vswt_test/Stamped\n'
        + STAMPED_MSG
    )
    assert message_definition('vswt_test/msg/Rich', [prefix]) == expected


def test_message_definition_maps_a_bare_header_to_std_msgs(prefix):
    expected = (
        BARE_HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
    )
    assert message_definition('vswt_test/msg/BareHeader', [prefix]) == expected


def test_message_definition_of_a_builtin_only_type_is_its_text(prefix):
    assert message_definition('std_msgs/msg/String', [prefix]) == STRING_MSG


def test_message_definition_searches_dirs_in_order(prefix, tmp_path):
    other = tmp_path / 'other'
    (other / 'share' / 'std_msgs' / 'msg').mkdir(parents=True)
    (other / 'share' / 'std_msgs' / 'msg' / 'String.msg').write_text('string other\n')
    assert message_definition('std_msgs/msg/String', [other, prefix]) == 'string other\n'
    assert (
        message_definition('std_msgs/msg/String', os.pathsep.join([str(prefix), str(other)]))
        == STRING_MSG
    )


def test_message_definition_errors_name_the_type(prefix):
    with pytest.raises(BagError, match='vswt_test/msg/Missing.*share/vswt_test/msg/Missing.msg'):
        message_definition('vswt_test/msg/Missing', [prefix])
    (prefix / 'share' / 'vswt_test' / 'msg' / 'Broken.msg').write_text('vswt_test/Missing x\n')
    with pytest.raises(BagError, match='vswt_test/Missing'):
        message_definition('vswt_test/msg/Broken', [prefix])
    with pytest.raises(BagError, match='pkg/msg/Type'):
        message_definition('not a type', [prefix])


# ---------------------------------------------------------------------------------------------
# QoS
# ---------------------------------------------------------------------------------------------

EXPECTED_QOS_YAML = (
    '- history: keep_last\n'
    '  depth: 10\n'
    '  reliability: reliable\n'
    '  durability: transient_local\n'
    '  deadline:\n'
    '    sec: 9223372036\n'
    '    nsec: 854775807\n'
    '  lifespan:\n'
    '    sec: 1\n'
    '    nsec: 500000000\n'
    '  liveliness: automatic\n'
    '  liveliness_lease_duration:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  avoid_ros_namespace_conventions: false\n'
    '- history: unknown\n'
    '  depth: 0\n'
    '  reliability: best_effort\n'
    '  durability: volatile\n'
    '  deadline:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  lifespan:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  liveliness: system_default\n'
    '  liveliness_lease_duration:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  avoid_ros_namespace_conventions: true'
)
QOS_DICTS = [
    {
        'history': 'keep_last',
        'depth': 10,
        'reliability': 'reliable',
        'durability': 'transient_local',
        'deadline': DURATION_INFINITE_NS,
        'lifespan': {'sec': 1, 'nsec': 500_000_000},
        'liveliness': 'automatic',
        'liveliness_lease_duration': 0,
        'avoid_ros_namespace_conventions': False,
    },
    {
        'history': 'UNKNOWN',
        'depth': 0,
        'reliability': 2,
        'durability': 'volatile',
        'deadline': 0,
        'lifespan': 0,
        'liveliness': 0,
        'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
        'avoid_ros_namespace_conventions': True,
    },
]


def test_qos_profiles_yaml_is_the_rosbag2_v9_text():
    assert qos_profiles_yaml(QOS_DICTS) == EXPECTED_QOS_YAML
    assert qos_profiles_yaml([]) == '[]'
    loaded = yaml.safe_load(EXPECTED_QOS_YAML)
    assert loaded[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert parse_qos_profiles_yaml(EXPECTED_QOS_YAML) == [
        QosProfile.from_any(d) for d in QOS_DICTS
    ]


def test_qos_v8_integer_text_parses_to_the_same_profiles():
    v8 = (
        '- history: 1\n  depth: 10\n  reliability: 1\n  durability: 1\n'
        '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  lifespan:\n    sec: 1\n    nsec: 500000000\n  liveliness: 1\n'
        '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
        '  avoid_ros_namespace_conventions: false'
    )
    assert (
        qos_profiles_yaml(parse_qos_profiles_yaml(v8))
        == EXPECTED_QOS_YAML.split('\n- history: unknown')[0]
    )


class _Enum:
    """Stands in for an rclpy policy enum member (IntEnum: .name and .value)."""

    def __init__(self, name, value):
        self.name, self.value = name, value


class _NameOnly:
    def __init__(self, name):
        self.name = name


class _Duration:
    def __init__(self, ns):
        self.nanoseconds = ns


class _RclpyLikeQoS:
    history = _Enum('KEEP_LAST', 1)
    depth = 10
    reliability = _Enum('RELIABLE', 1)
    durability = _NameOnly('TRANSIENT_LOCAL')
    deadline = _Duration(DURATION_INFINITE_NS)
    lifespan = _Duration(1_500_000_000)
    liveliness = _Enum('AUTOMATIC', 1)
    liveliness_lease_duration = _Duration(0)
    avoid_ros_namespace_conventions = False


def test_qos_from_rclpy_like_object():
    p = qos_profile_from_rclpy(_RclpyLikeQoS())
    assert p == QosProfile.from_any(QOS_DICTS[0])
    assert qos_profiles_yaml([_RclpyLikeQoS(), QOS_DICTS[1]]) == EXPECTED_QOS_YAML


@pytest.mark.parametrize(
    'bad',
    [
        {'history': 'keep_most'},
        {'reliability': 9},
        {'deadline': -1},
        {'depth': -3},
        {'colour': 'red'},
    ],
)
def test_qos_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        qos_profiles_yaml([bad])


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


# ---------------------------------------------------------------------------------------------
# Chunks, flush and truncation
# ---------------------------------------------------------------------------------------------


def _chunked_bag(bag_dir, prefix, ts, chunks=5, per_chunk=10):
    """Write a bag whose chunks hold exactly per_chunk messages each (flush() ends each)."""
    written = []
    with BagWriter(bag_dir, chunk_size=1 << 30, flush_interval_s=None) as w:
        c1 = w.add_topic(
            '/chatter',
            'std_msgs/msg/String',
            message_definition('std_msgs/msg/String', [prefix]),
            qos_profiles_yaml([QosProfile()]),
        )
        c2 = w.add_topic(
            '/stamped',
            'vswt_test/msg/Stamped',
            message_definition('vswt_test/msg/Stamped', [prefix]),
            qos_profiles_yaml([QosProfile()]),
        )
        k = 0
        for _ in range(chunks):
            for _ in range(per_chunk):
                if k % 2:
                    rec = ('/stamped', 1000 + k, _stamped(ts, k, k, 'f', float(k)))
                    w.write(c2, rec[1], rec[2])
                else:
                    rec = ('/chatter', 1000 + k, _string(ts, f'm{k}'))
                    w.write(c1, rec[1], rec[2])
                written.append(rec)
                k += 1
            w.flush()
    return written


def test_flush_ends_a_chunk_and_the_interval_flushes_on_write(tmp_path, prefix, typestore):
    _chunked_bag(tmp_path / 'a', prefix, typestore, chunks=4, per_chunk=7)
    with open(tmp_path / 'a' / 'a_0.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.chunk_count == 4
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert [(c.message_start_time, c.message_end_time) for c in chunks] == [
        (1000 + 7 * j, 1000 + 7 * j + 6) for j in range(4)
    ]
    with BagWriter(tmp_path / 'b', chunk_size=1 << 30, flush_interval_s=0.0) as w:
        c = w.add_topic(
            '/chatter',
            'std_msgs/msg/String',
            message_definition('std_msgs/msg/String', [prefix]),
            qos_profiles_yaml([QosProfile()]),
        )
        for i in range(5):
            w.write(c, i, _string(typestore, str(i)))
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as f:
        assert make_reader(f).get_summary().statistics.chunk_count == 5


@pytest.mark.parametrize(
    'where', ['middle_of_last_chunk', 'start_of_last_chunk', 'after_last_chunk', 'after_header']
)
@pytest.mark.parametrize('keep_metadata', [False, True])
def test_truncated_mcap_is_reported_with_the_complete_chunks(
    tmp_path, prefix, typestore, where, keep_metadata
):
    src = tmp_path / 'full'
    written = _chunked_bag(src, prefix, typestore, chunks=5, per_chunk=10)
    mcap_path = src / 'full_0.mcap'
    data = mcap_path.read_bytes()
    with open(mcap_path, 'rb') as f:
        summary = make_reader(f).get_summary()
    last = max(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    first = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    cut, expected = {
        'middle_of_last_chunk': (last.chunk_start_offset + last.chunk_length // 2, written[:40]),
        'start_of_last_chunk': (last.chunk_start_offset, written[:40]),
        'after_last_chunk': (last.chunk_start_offset + last.chunk_length + 3, written),
        'after_header': (first.chunk_start_offset - 5, []),
    }[where]
    dst = tmp_path / 'cut'
    dst.mkdir()
    (dst / 'full_0.mcap').write_bytes(data[:cut])
    if keep_metadata:
        shutil.copy(src / 'metadata.yaml', dst / 'metadata.yaml')

    s = read_bag_summary(dst)
    assert s.truncated is True
    assert s.message_count == len(expected)
    assert s.has_metadata_yaml is keep_metadata
    counts = {t: v.message_count for t, v in s.topics.items()}
    exp_counts = {'/chatter': 0, '/stamped': 0} if (keep_metadata or expected) else {}
    for topic, _, _ in expected:
        exp_counts[topic] += 1
    assert counts == exp_counts
    if expected:
        assert (s.start_ns, s.end_ns) == (expected[0][1], expected[-1][1])
        assert s.topics['/stamped'].type == 'vswt_test/msg/Stamped'
    assert any('complete chunk' in note for note in s.notes)
    if keep_metadata and len(expected) != 50:
        assert any('metadata.yaml counts 50 messages in all' in note for note in s.notes)
    assert [(t, ts, d) for t, _, ts, d in iter_messages(dst)] == expected
    assert len(list(iter_decoded(dst))) == len(expected)


def _run_and_kill(script):
    env = dict(os.environ, PYTHONPATH=str(Path(bag.__file__).resolve().parents[1]))
    proc = subprocess.run(
        [sys.executable, '-c', textwrap.dedent(script)], env=env, capture_output=True, timeout=60
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()


def test_a_killed_writer_loses_only_the_unflushed_chunk(tmp_path, prefix, typestore):
    bag_dir = tmp_path / 'killed'
    payloads = [_string(typestore, f'k{i}') for i in range(80)]
    _run_and_kill(
        f"""
        import os, signal
        from vswt_bag import BagWriter, QosProfile, message_definition, qos_profiles_yaml
        payloads = {payloads!r}
        w = BagWriter({str(bag_dir)!r}, chunk_size=1 << 30, flush_interval_s=None)
        c = w.add_topic("/chatter", "std_msgs/msg/String",
                        message_definition("std_msgs/msg/String", [{str(prefix)!r}]),
                        qos_profiles_yaml([QosProfile()]))
        for i in range(50):
            w.write(c, 1000 + i, payloads[i])
        w.write_metadata()
        for i in range(50, 80):
            w.write(c, 1000 + i, payloads[i])
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    s = read_bag_summary(bag_dir)
    assert (s.truncated, s.message_count, s.topics['/chatter'].message_count) == (True, 50, 50)
    assert (s.start_ns, s.end_ns) == (1000, 1049)
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 50
    assert [d for _, _, _, d in iter_messages(bag_dir)] == payloads[:50]


def test_chunks_closed_by_size_reach_the_file_at_once(tmp_path, prefix, typestore):
    """No user-space buffer: every chunk closed by size survives a SIGKILL."""
    payloads = [_string(typestore, f'size{i:04d}') for i in range(203)]
    script = """
        import os, signal, sys
        from vswt_bag import BagWriter, QosProfile, message_definition, qos_profiles_yaml
        payloads = {payloads!r}
        w = BagWriter({bag!r}, compression="none", chunk_size=256, flush_interval_s=None)
        c = w.add_topic("/chatter", "std_msgs/msg/String",
                        message_definition("std_msgs/msg/String", [{prefix!r}]),
                        qos_profiles_yaml([QosProfile()]))
        for i, p in enumerate(payloads):
            w.write(c, 1000 + i, p)
        if {kill}:
            os.kill(os.getpid(), signal.SIGKILL)
        w.close()
        """
    ref, killed = tmp_path / 'ref', tmp_path / 'killed'
    env = dict(os.environ, PYTHONPATH=str(Path(bag.__file__).resolve().parents[1]))
    subprocess.run(
        [
            sys.executable,
            '-c',
            textwrap.dedent(
                script.format(payloads=payloads, bag=str(ref), prefix=str(prefix), kill=False)
            ),
        ],
        env=env,
        check=True,
        timeout=60,
    )
    _run_and_kill(script.format(payloads=payloads, bag=str(killed), prefix=str(prefix), kill=True))
    with open(ref / 'ref_0.mcap', 'rb') as f:
        chunks = sorted(
            make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset
        )
    last = chunks[-1]
    in_progress = (
        last.message_end_time - last.message_start_time + 1 if last.uncompressed_size <= 256 else 0
    )
    expected = len(payloads) - in_progress
    assert len(chunks) > 10 and 0 < in_progress < len(payloads)
    s = read_bag_summary(killed)
    assert (s.truncated, s.message_count, s.compression) == (True, expected, 'none')
    assert [d for _, _, _, d in iter_messages(killed)] == payloads[:expected]


class _LimitedFile(bag.writer._DirectFile):
    """A _DirectFile on a disk with ``room`` bytes.

    Like the kernel, a write that does not fit writes what fits, then the next one fails
    (``errno``: ENOSPC, EFBIG).
    """

    room = None
    errno = 28

    def write(self, data):
        view = memoryview(data)
        total = len(view)
        if self.room is not None and self._pos + total > self.room:
            fits = max(self.room - self._pos, 0)
            os.write(self._fd, view[:fits])
            self._pos += fits
            raise OSError(self.errno, os.strerror(self.errno))
        return super().write(data)


ENDING_RANK = {'none': 0, 'footer': 1, 'index': 2, 'summary': 3}


def _failing_bag(bag_dir, prefix, ts, monkeypatch, room_after, errno=28, big=200_000):
    """Write three flushed chunks, then one that does not fit on the disk.

    The three chunks hold 10 /chatter messages each (log times not in order); the last one
    of ``big`` bytes hits a disk with ``room_after`` bytes left after them.

    Returns
    -------
    tuple
        The writer, its BagWriteError and the kept payloads in log-time order.
    """
    limited = type('Limited', (_LimitedFile,), {'errno': errno})
    monkeypatch.setattr(bag.writer, '_DirectFile', limited)
    w = BagWriter(bag_dir, compression='none', chunk_size=1 << 30, flush_interval_s=None)
    c = w.add_topic(
        '/chatter',
        'std_msgs/msg/String',
        message_definition('std_msgs/msg/String', [prefix]),
        qos_profiles_yaml([QosProfile()]),
    )
    kept = []
    for i in range(30):
        t = 1000 + i - (5 if i % 4 == 1 else 0)   # as a recorder logs: not always in order
        kept.append((t, _string(ts, f'kept {i}')))
        w.write(c, t, kept[-1][1])
        if i % 10 == 9:
            w.flush()
    limited.room = w._out.tell() + room_after
    w.write(c, 2000, _string(ts, 'x' * big))
    with pytest.raises(bag.BagWriteError) as info:
        w.flush()
    return w, info.value, [d for _, d in sorted(kept, key=lambda r: r[0])]


def _rosbags_payloads(path):
    with AnyReader([path]) as reader:
        return [bytes(raw) for _, _, raw in reader.messages()]


@pytest.mark.parametrize('errno, fix', [
    (28, 'free disk space or record to another file system'),
    (27, 'raise the file size limit (ulimit -f) or record a shorter run'),
])
def test_a_full_disk_ends_the_writer_with_a_finished_bag(
    tmp_path, prefix, typestore, monkeypatch, errno, fix
):
    bag_dir = tmp_path / 'full'
    w, err, kept = _failing_bag(bag_dir, prefix, typestore, monkeypatch, 64_000, errno)
    text = str(err)
    assert '\n' not in text
    assert text == (
        f'cannot write {bag_dir / "full_0.mcap"}: {os.strerror(errno)} (errno {errno}); '
        f'the bag keeps the 30 messages written before (finished, with metadata.yaml); {fix}'
    )
    assert (err.errno, err.kept_messages, err.ending, err.metadata_written) == (
        errno, 30, 'summary', True)
    # the writer is done: every later call says why, close() has nothing left to do
    with pytest.raises(bag.BagWriteError, match='cannot write'):
        w.write('/chatter', 3000, kept[0])
    w.close()
    # a complete bag: the seeking readers and metadata.yaml agree on the 30 messages
    assert _rosbags_payloads(bag_dir) == kept
    s = read_bag_summary(bag_dir)
    assert (s.truncated, s.message_count) == (False, 30)
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 30
    assert info['topics_with_message_count'][0]['message_count'] == 30
    with open(bag_dir / 'full_0.mcap', 'rb') as f:
        stats = make_reader(f).get_summary().statistics
    assert (stats.message_count, stats.chunk_count) == (30, 3)


@pytest.mark.slow
def test_the_ending_after_a_failure_is_the_largest_that_fits(tmp_path, prefix, typestore,
                                                             monkeypatch):
    """Read the 30 kept messages back whatever ending fits after the last chunk.

    Room after the last complete chunk from 0 to 3 kB: summary, index, bare footer, or a
    cut.
    """
    endings = []
    for room in range(0, 3000, 75):
        bag_dir = tmp_path / f'room{room}'
        w, err, kept = _failing_bag(bag_dir, prefix, typestore, monkeypatch, room, big=20_000)
        endings.append(err.ending)
        mcap_path = bag_dir / f'room{room}_0.mcap'
        assert mcap_path.stat().st_size <= w._durable.pos + room
        assert err.kept_messages == 30 and err.metadata_written
        assert f'({bag.BagWriteError.ENDINGS[err.ending]}, with metadata.yaml)' in str(err)
        s = read_bag_summary(bag_dir)
        assert (s.truncated, s.message_count) == (err.ending == 'none', 30)
        assert [d for _, _, _, d in iter_messages(bag_dir)] == kept
        if err.ending in ('summary', 'index'):
            assert _rosbags_payloads(bag_dir) == kept        # indexed: in log-time order
        if err.ending == 'summary':                          # mcap's needs the channels
            with open(mcap_path, 'rb') as f:
                got = [m.data for _, _, m in make_reader(f).iter_messages()]
            assert got == kept
        if err.ending == 'footer':
            assert mcap_path.stat().st_size == w._durable.pos + 50
        if err.ending == 'none':
            # cut exactly after the third chunk: no partial record for readers to stumble on
            assert mcap_path.stat().st_size == w._durable.pos
        # mcap's non-seeking reader reads every ending in file order (a cut one up to its end)
        got = []
        with open(mcap_path, 'rb') as f:
            try:
                for r in StreamReader(f, skip_magic=False).records:
                    if isinstance(r, Message):
                        got.append(r.data)
            except EndOfFile:
                assert err.ending == 'none'
        assert sorted(got) == sorted(kept) and len(got) == 30
    assert endings == sorted(endings, key=ENDING_RANK.get)
    assert set(endings) == set(ENDING_RANK), endings


def test_a_bag_whose_metadata_cannot_be_written_still_reads(tmp_path, prefix, typestore,
                                                            monkeypatch):
    def no_space(self):
        raise OSError(28, os.strerror(28))

    monkeypatch.setattr(BagWriter, '_write_metadata_file', no_space)
    bag_dir = tmp_path / 'nometa'
    _, err, kept = _failing_bag(bag_dir, prefix, typestore, monkeypatch, 64_000)
    assert (err.ending, err.metadata_written) == ('summary', False)
    assert 'without metadata.yaml' in str(err)
    assert not (bag_dir / 'metadata.yaml').exists()
    assert _rosbags_payloads(bag_dir / 'nometa_0.mcap') == kept


def test_a_chunk_closed_by_size_counts_as_kept(tmp_path, prefix, typestore, monkeypatch):
    """Chunks the writer closes by size (not by flush()) are kept after a failure too."""
    limited = type('Limited', (_LimitedFile,), {})
    monkeypatch.setattr(bag.writer, '_DirectFile', limited)
    bag_dir = tmp_path / 'bysize'
    w = BagWriter(bag_dir, compression='none', chunk_size=256, flush_interval_s=None)
    c = w.add_topic('/chatter', 'std_msgs/msg/String',
                    message_definition('std_msgs/msg/String', [prefix]),
                    qos_profiles_yaml([QosProfile()]))
    payloads = [_string(typestore, f'size{i:04d}' * 4) for i in range(40)]
    written = 0
    with pytest.raises(bag.BagWriteError) as info:
        for i, data in enumerate(payloads):
            if i == 30:
                limited.room = w._out.tell() + 20_000   # room for the footer, not more
                data = _string(typestore, 'y' * 30_000)
            w.write(c, 1000 + i, data)
            written += 1
    assert written == 30
    kept = info.value.kept_messages
    assert 20 < kept <= 30 and info.value.ending == 'summary'
    assert _rosbags_payloads(bag_dir) == payloads[:kept]


# ---------------------------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------------------------


def test_writer_refuses_a_non_empty_directory_and_accepts_an_empty_one(tmp_path):
    used = tmp_path / 'used'
    used.mkdir()
    (used / 'old.txt').write_text('x')
    with pytest.raises(BagError) as err:
        BagWriter(used)
    assert str(used) in str(err.value) and '\n' not in str(err.value)
    assert 'new directory' in str(err.value)
    empty = tmp_path / 'empty'
    empty.mkdir()
    with BagWriter(empty) as w:
        assert w.mcap_path == empty.absolute() / 'empty_0.mcap'
    assert (empty / 'metadata.yaml').is_file()


def test_writer_argument_errors(tmp_path, prefix, typestore):
    text = message_definition('std_msgs/msg/String', [prefix])
    qos = qos_profiles_yaml([QosProfile()])
    with pytest.raises(BagError, match='compression'):
        BagWriter(tmp_path / 'x', compression='gzip')
    with pytest.raises(BagError, match='compressionLevel'):
        BagWriter(tmp_path / 'y', storage_config={'compressionLevel': 'Fast'})
    w = BagWriter(tmp_path / 'z')
    with pytest.raises(BagError, match='pkg/msg/Type'):
        w.add_topic('/a', 'std_msgs/String', text, qos)
    with pytest.raises(BagError, match='QoS'):
        w.add_topic('/a', 'std_msgs/msg/String', text, 'history: [')
    cid = w.add_topic('/a', 'std_msgs/msg/String', text, qos)
    assert w.add_topic('/a', 'std_msgs/msg/String', text, qos) == cid
    with pytest.raises(BagError, match='already registered'):
        w.add_topic('/a', 'std_msgs/msg/String', text, qos_profiles_yaml([QosProfile(depth=1)]))
    with pytest.raises(BagError, match='add_topic'):
        w.write('/nope', 1, b'')
    with pytest.raises(BagError, match='uint64'):
        w.write(cid, -1, _string(typestore, 'x'))
    w.close()
    w.close()
    with pytest.raises(BagError, match='closed'):
        w.write(cid, 1, _string(typestore, 'x'))


def test_storage_config_overrides_compression_and_chunk_size(tmp_path, prefix, typestore):
    cfg = tmp_path / 'storage.yaml'
    cfg.write_text('compression: Lz4\nchunkSize: 200\n')
    with BagWriter(
        tmp_path / 's', compression='zstd', storage_config=cfg, flush_interval_s=None
    ) as w:
        c = w.add_topic(
            '/a',
            'std_msgs/msg/String',
            message_definition('std_msgs/msg/String', [prefix]),
            qos_profiles_yaml([QosProfile()]),
        )
        for i in range(20):
            w.write(c, i, _string(typestore, 'x' * 40))
    with open(tmp_path / 's' / 's_0.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    assert {ci.compression for ci in summary.chunk_indexes} == {'lz4'}
    assert summary.statistics.chunk_count >= 5
    assert read_bag_summary(tmp_path / 's').compression == 'lz4'


def test_reader_errors_are_one_line_bag_errors(tmp_path):
    with pytest.raises(BagError, match='does not exist') as err:
        read_bag_summary(tmp_path / 'missing')
    assert '\n' not in str(err.value)
    (tmp_path / 'nothing').mkdir()
    with pytest.raises(BagError, match='neither metadata.yaml nor any .mcap'):
        read_bag_summary(tmp_path / 'nothing')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk_0.mcap').write_bytes(b'SQLite format 3\x00' + b'\x00' * 100)
    with pytest.raises(BagError, match='not an MCAP file'):
        read_bag_summary(junk)
    with pytest.raises(BagError, match='not an MCAP file'):
        list(iter_messages(junk))
    listed = tmp_path / 'listed'
    listed.mkdir()
    (listed / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n'
        '  relative_file_paths:\n    - gone_0.mcap\n'
    )
    with pytest.raises(BagError, match='gone_0.mcap'):
        read_bag_summary(listed)

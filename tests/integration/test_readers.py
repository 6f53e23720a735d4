"""The bag layout read by three independent readers.

rosbags (AnyReader on the bag directory), mcap-ros2-support (on the .mcap file) and @mcap/core on
Node.js (tools/mcap_js/read_bag.mjs, installed by tools/setup_node_reader.sh). Each must see every
topic metadata.yaml lists, with its type, its ros2msg schema and its message count.
"""

import json
import shutil
import subprocess

import yaml
from helpers import ROOT, require

NODE_READER = ROOT / 'tools' / 'mcap_js' / 'read_bag.mjs'


def expected_topics(bag_dir):
    """topic -> (type, count) from metadata.yaml, the recorder's own account."""
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    out = {t['topic_metadata']['name']: (t['topic_metadata']['type'], t['message_count'])
           for t in info['topics_with_message_count']}
    assert sum(c for _, c in out.values()) == info['message_count']
    return out


def mcap_schemas(bag_dir):
    """Return schema name -> (encoding, text) as the mcap library reads them."""
    from mcap.reader import make_reader
    (mcap_file,) = bag_dir.glob('*.mcap')
    with open(mcap_file, 'rb') as f:
        summary = make_reader(f).get_summary()
    return {s.name: (s.encoding, s.data.decode()) for s in summary.schemas.values()}


def test_rosbags_anyreader_on_the_directory(recorded):  # noqa: F811
    from rosbags.highlevel import AnyReader
    bag_dir = recorded / 'bag'
    expected = expected_topics(bag_dir)
    counts = {}
    with AnyReader([bag_dir]) as reader:
        seen = {c.topic: c.msgtype for c in reader.connections}
        assert seen == {t: typ for t, (typ, _) in expected.items()}
        for conn in reader.connections:
            assert conn.msgdef.format == 'msg' or conn.msgdef.data   # schema text carried
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)     # nested types resolve
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/state_estimate':
                assert msg.header.stamp.sec >= 0
    assert counts == {t: c for t, (_, c) in expected.items() if c}


def test_mcap_ros2_support_on_the_file(recorded):  # noqa: F811
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    bag_dir = recorded / 'bag'
    expected = expected_topics(bag_dir)
    (mcap_file,) = bag_dir.glob('*.mcap')
    counts, types = {}, {}
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == 'ros2'
        summary = reader.get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            types[channel.topic] = schema.name
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            assert 'offered_qos_profiles' in channel.metadata
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/disturbance_estimate':
                assert len(msg.disturbance) == 8
    assert types == {t: typ for t, (typ, _) in expected.items()}
    assert counts == {t: c for t, (_, c) in expected.items() if c}


def test_mcap_core_on_nodejs(recorded):  # noqa: F811
    node = shutil.which('node')
    if node is None or shutil.which('npm') is None:
        require('node/npm not found: the @mcap/core reader needs Node.js '
                    '(apt-get install nodejs npm, then tools/setup_node_reader.sh)')
    if not (ROOT / 'tools' / 'mcap_js' / 'node_modules' / '@mcap' / 'core').is_dir():
        require('@mcap/core is not installed: run tools/setup_node_reader.sh '
                    '(make setup does)')
    bag_dir = recorded / 'bag'
    expected = expected_topics(bag_dir)
    proc = subprocess.run([node, str(NODE_READER), str(bag_dir)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got['profile'] == 'ros2'
    assert got['logTimeOrdered'] is True
    assert got['metadataRecords'] == ['rosbag2']
    assert got['messageCount'] == got['statisticsMessageCount'] == \
        sum(c for _, c in expected.values())
    assert {t: (v['schemaName'], v['count']) for t, v in got['topics'].items()} == expected
    for v in got['topics'].values():
        assert v['schemaEncoding'] == 'ros2msg' and v['messageEncoding'] == 'cdr'
        assert v['count'] == v['statisticsCount']
        assert 'offered_qos_profiles' in v['metadata']
    assert {name: (s['encoding'], s['text']) for name, s in got['schemas'].items()} == \
        mcap_schemas(bag_dir)

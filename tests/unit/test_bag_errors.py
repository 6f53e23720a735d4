"""Tests of vswt_bag: Argument and reader errors: one line each."""

from __future__ import annotations

import pytest
from bag_helpers import (
    _string,
)
from mcap.reader import make_reader

from vswt_bag import (
    BagError,
    BagWriter,
    QosProfile,
    iter_messages,
    message_definition,
    qos_profiles_yaml,
    read_bag_summary,
)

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

"""Tests of vswt_bag: Chunks, flush and truncation; a failing disk."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from bag_helpers import (
    _stamped,
    _string,
)
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader

import vswt_bag as bag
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

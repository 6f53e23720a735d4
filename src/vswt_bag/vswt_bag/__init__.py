"""rosbag2 (ROS 2 Jazzy) bags in MCAP storage, written and read without ROS.

Modules (the shape of ``rosbags.rosbag2``): :mod:`.errors` (BagError, BagWriteError),
:mod:`.msgdef` (message definitions), :mod:`.qos` (offered QoS profiles), :mod:`.metadata`
(format constants, metadata.yaml), :mod:`.writer` (BagWriter), :mod:`.reader` (messages in
log-time order), :mod:`.summary` (topics, counts, times). Everything public is importable
from the package itself (``from vswt_bag import BagWriter``).

A bag is a directory ``<bag_dir>`` holding ``<name>_0.mcap`` (``name`` is the directory's
base name) and ``metadata.yaml``, laid out as rosbag2 Jazzy writes them, so that
``ros2 bag info/play``, rosbags, mcap-ros2-support and Foxglove read them:

* MCAP header profile ``ros2``; one schema per message type, named ``pkg/msg/Type``, encoding
  ``ros2msg``, text as built by :func:`message_definition`; one channel per topic, message
  encoding ``cdr``, channel metadata ``offered_qos_profiles`` (YAML text, see
  :func:`qos_profiles_yaml`) and ``topic_type_hash`` (only when a hash is given).
* ``metadata.yaml``: ``rosbag2_bagfile_information`` version 9, storage ``mcap``. In version 9
  ``offered_qos_profiles`` is a YAML *sequence* (not a string as in versions 4-8) holding the
  same profiles as the channel metadata text; rosbag2 Jazzy refuses a string there.
* An MCAP metadata record ``rosbag2`` with key ``serialized_metadata`` (the same mapping as
  metadata.yaml without its root key) is written on close, as rosbag2's MCAP plugin does.
* Compression is MCAP chunk compression (zstd, lz4 or none); rosbag2's own file/message
  compression is not used, so ``compression_format`` and ``compression_mode`` are ``""``.

Chunk and flush policy (what a killed writer loses)
---------------------------------------------------
Messages are collected in an in-memory MCAP chunk. A chunk is compressed and written to the
file when it exceeds ``chunk_size`` bytes (default 256 KiB uncompressed), when
``flush_interval_s`` seconds (default 1.0, wall clock, checked on each :meth:`BagWriter.write`)
have passed since the last chunk was written, or on :meth:`BagWriter.flush`. The file is
written without a user-space buffer: every finished chunk is in the operating system's hands
at once. A writer killed by a signal therefore loses only the chunk being built (at most
``chunk_size`` bytes or ``flush_interval_s`` of data while messages keep coming; a recorder
that may go idle should call ``flush()`` from a timer). A machine crash can lose more unless
``fsync=True`` is given (each flush then fsyncs).

A killed writer leaves an MCAP file without its data end, summary and footer, possibly ending
in a partial chunk, and no metadata.yaml (unless :meth:`BagWriter.write_metadata` was
called). Readers that need the footer reject such a file (rosbags: "File end magic is
invalid"; mcap's seeking reader: a record-length error); :func:`read_bag_summary`,
:func:`iter_messages` and :func:`iter_decoded` here fall back to a sequential scan and give
every message of every complete chunk (``truncated=True`` in the summary).

``write_metadata()`` (flush, then rewrite metadata.yaml atomically with the counts so far) is
provided for recorders that want a metadata.yaml that is at most one refresh old.

Write failures (disk full, file size limit)
-------------------------------------------
An ``OSError`` while the MCAP file is written (``ENOSPC``, ``EFBIG``, ``EDQUOT``, ``EIO``)
ends the writer: :meth:`BagWriter.write`, :meth:`BagWriter.flush` or :meth:`BagWriter.close`
raises :class:`BagWriteError` (one line: the file, the cause and errno, what was kept, the
fix), and every later call raises it again. Before it raises, the writer finalises the bag as
far as the disk allows:

1. The file is cut back to the end of the last chunk written completely (with its message
   indexes), so a partial record never remains at the end.
2. The file is finished for the messages of those chunks, with the largest ending that
   fits, each attempt cut back if it does not (``BagWriteError.ending``):

   ``'summary'``
       the rosbag2 metadata record, the full summary and the footer, as :meth:`close`;
   ``'index'``
       statistics, chunk indexes and the footer (a few kB; schemas and channels are only
       in the chunks): rosbags reads the bag in log-time order (mcap's seeking reader
       needs the summary's channels: use its non-seeking reader);
   ``'footer'``
       a data end record and a footer without summary (50 bytes): readers scan the chunks
       (rosbags refuses such a file if its log times are not in order);
   ``'none'``
       no footer: :func:`read_bag_summary`, :func:`iter_messages` and mcap's non-seeking
       reader give every message of the complete chunks (``truncated=True``).
3. metadata.yaml is written with the counts of those chunks (skipped if it cannot be).

The summary and index endings need the mcap writer's summary state (statistics, chunk
indexes) put back to the last complete chunk; that relies on attributes of mcap 1.6
(pinned in requirements.txt), and with a version that lacks them the ending is ``'footer'``
at best.
"""

from __future__ import annotations

from .errors import BagError, BagWriteError
from .metadata import DURATION_INFINITE_NS, METADATA_FILENAME
from .msgdef import message_definition
from .qos import QosProfile, parse_qos_profiles_yaml, qos_profile_from_rclpy, qos_profiles_yaml
from .reader import iter_decoded, iter_messages, topic_schemas
from .summary import BagSummary, TopicSummary, read_bag_summary, resolve_bag_arg
from .writer import BagWriter

__all__ = [
    'METADATA_FILENAME',
    'BagError',
    'BagSummary',
    'BagWriteError',
    'BagWriter',
    'DURATION_INFINITE_NS',
    'QosProfile',
    'TopicSummary',
    'iter_decoded',
    'iter_messages',
    'message_definition',
    'parse_qos_profiles_yaml',
    'qos_profile_from_rclpy',
    'qos_profiles_yaml',
    'read_bag_summary',
    'resolve_bag_arg',
    'topic_schemas',
]


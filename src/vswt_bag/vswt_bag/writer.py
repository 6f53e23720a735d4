"""Writing rosbag2 bags in MCAP storage (chunk, flush and write-failure policy: see the package)."""

from __future__ import annotations

import dataclasses
import errno as errno_codes
import os
import re
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.writer import CompressionType, IndexType, Writer

from .errors import BagError, BagWriteError
from .mcap_private import restore_state, summary_without_repeats, writer_state
from .metadata import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_FLUSH_INTERVAL_S,
    LIBRARY,
    MCAP_MAGIC,
    MESSAGE_ENCODING,
    METADATA_FILENAME,
    METADATA_VERSION,
    PROFILE,
    ROS_DISTRO,
    SCHEMA_ENCODING,
    STORAGE_ID,
    TIME_MAX_NS,
    dump_metadata_yaml,
)
from .qos import QosProfile, parse_qos_profiles_yaml, qos_profiles_yaml

# --------------------------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------------------------


class _DirectFile:
    """Unbuffered file for mcap.Writer: every write goes to the OS at once.

    Deliberately not an io.RawIOBase (mcap.Writer would wrap that in a BufferedWriter).
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        total = len(view)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._pos += total
        return total

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._fd)

    def truncate(self, size: int) -> None:
        """Cut the file to ``size`` bytes and write on from there."""
        os.ftruncate(self._fd, size)
        os.lseek(self._fd, size, os.SEEK_SET)
        self._pos = size

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclasses.dataclass
class _Durable:
    """What the file holds after its last complete chunk (see "Write failures")."""

    pos: int
    topic_counts: dict[str, int]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    mcap_state: tuple | None


def _end_without_summary(data_section_crc: int) -> bytes:
    """Build the data end, a footer without summary and the closing magic (50 bytes)."""
    builder = RecordBuilder()
    DataEnd(data_section_crc).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return builder.end() + MCAP_MAGIC


@dataclasses.dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    qos_yaml: str
    qos_profiles: list[QosProfile]
    type_description_hash: str
    message_count: int = 0
    next_sequence: int = 1


_COMPRESSION = {
    'zstd': CompressionType.ZSTD,
    'lz4': CompressionType.LZ4,
    'none': CompressionType.NONE,
    '': CompressionType.NONE,
}
_TYPE_NAME_RE = re.compile(r'^[A-Za-z0-9_]+/msg/[A-Za-z0-9_]+$')
_STORAGE_CONFIG_BOOL_KEYS = {
    'noChunking',
    'noChunkCRC',
    'enableDataCRC',
    'noRepeatedSchemas',
    'noRepeatedChannels',
    'noStatistics',
    'noSummaryOffsets',
    'noMessageIndex',
    'noChunkIndex',
    'noMetadataIndex',
    'noAttachmentIndex',
}


class BagWriter:
    """Write a rosbag2 (Jazzy, MCAP) bag directory. Thread-safe; a context manager.

    ``BagWriter(bag_dir, compression="zstd"|"lz4"|"none", chunk_size=256 KiB,
    flush_interval_s=1.0, storage_config=None, custom_data=None, fsync=False)``

    ``storage_config`` is a mapping, or the path of a YAML file, with keys of rosbag2's MCAP
    storage config (they override the keyword arguments): ``compression`` (None/Lz4/Zstd),
    ``chunkSize``, and the booleans noChunking, noChunkCRC, enableDataCRC, noRepeatedSchemas,
    noRepeatedChannels, noStatistics, noSummaryOffsets, noMessageIndex, noChunkIndex,
    noMetadataIndex, noAttachmentIndex. Other keys (compressionLevel, forceCompression,
    noSummary, ...) raise BagError. ``flush_interval_s=None`` disables the time-based flush.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike,
        *,
        compression: str = 'zstd',
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float | None = DEFAULT_FLUSH_INTERVAL_S,
        storage_config: Mapping[str, Any] | str | os.PathLike | None = None,
        custom_data: Mapping[str, str] | None = None,
        fsync: bool = False,
    ) -> None:
        options = self._options(compression, chunk_size, storage_config)
        self.bag_dir = Path(bag_dir).absolute()
        if self.bag_dir.exists():
            if not self.bag_dir.is_dir():
                raise BagError(
                    f'bag path {self.bag_dir} exists and is not a directory; choose another path'
                )
            if any(self.bag_dir.iterdir()):
                raise BagError(
                    f'bag directory {self.bag_dir} already exists and is not empty; '
                    'choose a new directory or remove the old bag'
                )
        else:
            try:
                self.bag_dir.mkdir(parents=True)
            except OSError as exc:
                raise BagError(
                    f'cannot create bag directory {self.bag_dir}: {exc.strerror}; '
                    'check the path and permissions'
                ) from None
        self.file_name = f'{self.bag_dir.name}_0.mcap'
        self.mcap_path = self.bag_dir / self.file_name
        self.metadata_path = self.bag_dir / METADATA_FILENAME
        self.compression = options['compression_name']
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._lock = threading.RLock()
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._schemas: dict[str, tuple[int, str]] = {}
        self._message_count = 0
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False
        self._failure: BagWriteError | None = None
        self._out = _DirectFile(self.mcap_path)
        self._writer = Writer(
            self._out,  # type: ignore[arg-type]  # a binary file-like object (write, tell)
            chunk_size=options['chunk_size'],
            compression=options['compression'],
            index_types=options['index_types'],
            repeat_channels=options['repeat_channels'],
            repeat_schemas=options['repeat_schemas'],
            use_chunking=options['use_chunking'],
            use_statistics=options['use_statistics'],
            use_summary_offsets=options['use_summary_offsets'],
            enable_crcs=options['enable_crcs'],
            enable_data_crcs=options['enable_data_crcs'],
        )
        try:
            self._writer.start(profile=PROFILE, library=LIBRARY)
        except OSError as exc:
            self._out.close()
            raise BagError(
                f'cannot write {self.mcap_path}: {exc.strerror or exc}; '
                'check free space and permissions'
            ) from None
        self._last_flush = time.monotonic()
        self._durable = _Durable(self._out.tell(), {}, 0, None, None, writer_state(self._writer))

    @staticmethod
    def _options(compression: str, chunk_size: int, storage_config: Any) -> dict[str, Any]:
        cfg: dict[str, Any] = {}
        if storage_config is not None:
            if isinstance(storage_config, Mapping):
                cfg = dict(storage_config)
            else:
                try:
                    loaded = yaml.safe_load(Path(storage_config).read_text())
                except (OSError, yaml.YAMLError) as exc:
                    raise BagError(
                        f'cannot read storage config {storage_config}: {exc}; '
                        'pass a readable YAML mapping'
                    ) from None
                if loaded is None:
                    loaded = {}
                if not isinstance(loaded, dict):
                    raise BagError(
                        f'storage config {storage_config} is not a YAML mapping; '
                        'write key: value lines'
                    )
                cfg = loaded
        unknown = set(cfg) - _STORAGE_CONFIG_BOOL_KEYS - {'compression', 'chunkSize'}
        if unknown:
            raise BagError(
                f'storage config keys {sorted(unknown)} are not supported by this writer; '
                'supported: '
                f'compression, chunkSize, {", ".join(sorted(_STORAGE_CONFIG_BOOL_KEYS))}'
            )
        if 'compression' in cfg:
            compression = str(cfg['compression'])
        if 'chunkSize' in cfg:
            chunk_size = cfg['chunkSize']
        name = compression.strip().lower()
        if name not in _COMPRESSION:
            raise BagError(f'compression {compression!r} is not one of zstd, lz4, none')
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise BagError(f'chunk size {chunk_size!r} is not a positive integer number of bytes')
        flag = {k: bool(cfg.get(k, False)) for k in _STORAGE_CONFIG_BOOL_KEYS}
        index_types = IndexType.ALL
        for key, it in (
            ('noMessageIndex', IndexType.MESSAGE),
            ('noChunkIndex', IndexType.CHUNK),
            ('noMetadataIndex', IndexType.METADATA),
            ('noAttachmentIndex', IndexType.ATTACHMENT),
        ):
            if flag[key]:
                index_types &= ~it
        return {
            'compression_name': 'none' if name in ('', 'none') else name,
            'compression': _COMPRESSION[name],
            'chunk_size': chunk_size,
            'index_types': index_types,
            'repeat_channels': not flag['noRepeatedChannels'],
            'repeat_schemas': not flag['noRepeatedSchemas'],
            'use_chunking': not flag['noChunking'],
            'use_statistics': not flag['noStatistics'],
            'use_summary_offsets': not flag['noSummaryOffsets'],
            'enable_crcs': not flag['noChunkCRC'],
            'enable_data_crcs': flag['enableDataCRC'],
        }

    # -- topics and messages ------------------------------------------------------------------

    def add_topic(
        self,
        name: str,
        type_name: str,
        message_definition_text: str,
        offered_qos_profiles_yaml: str | Sequence[Any],
        type_description_hash: str = '',
    ) -> int:
        """Register a topic and return its channel id.

        ``message_definition_text`` is the ``ros2msg`` text (see :func:`message_definition`);
        ``offered_qos_profiles_yaml`` the text of :func:`qos_profiles_yaml` (a list of profiles
        is also accepted; any input is normalized to that canonical text, which goes to the
        channel metadata and, as a YAML sequence, to metadata.yaml). ``type_description_hash``
        (``RIHS01_...``) goes to channel metadata ``topic_type_hash`` when not empty.
        Registering the same topic again with identical arguments returns the same id.
        """
        if not isinstance(name, str) or not name:
            raise BagError(f"topic name {name!r} is empty or not a string; pass e.g. '/wind'")
        if not _TYPE_NAME_RE.match(type_name or ''):
            raise BagError(
                f'message type {type_name!r} is not of the form pkg/msg/Type; '
                "pass e.g. 'std_msgs/msg/String'"
            )
        if not message_definition_text:
            raise BagError(
                f'empty message definition for {type_name}; '
                f'pass message_definition({type_name!r}, search_dirs)'
            )
        try:
            profiles = parse_qos_profiles_yaml(offered_qos_profiles_yaml)
        except ValueError as exc:
            raise BagError(
                f'offered QoS profiles for {name} are invalid ({exc}); '
                'build them with qos_profiles_yaml()'
            ) from None
        qos_yaml = qos_profiles_yaml(profiles)
        type_description_hash = type_description_hash or ''
        with self._lock:
            self._check_open()
            existing = self._topics.get(name)
            if existing is not None:
                if (existing.type_name, existing.qos_yaml, existing.type_description_hash) == (
                    type_name,
                    qos_yaml,
                    type_description_hash,
                ) and self._schemas[type_name][1] == message_definition_text:
                    return existing.channel_id
                raise BagError(
                    f'topic {name} is already registered with another type, QoS or hash; '
                    'use one registration per topic'
                )
            schema = self._schemas.get(type_name)
            if schema is None:
                schema_id = self._writer.register_schema(
                    name=type_name,
                    encoding=SCHEMA_ENCODING,
                    data=message_definition_text.encode('utf-8'),
                )
                self._schemas[type_name] = (schema_id, message_definition_text)
            else:
                schema_id, text = schema
                if text != message_definition_text:
                    raise BagError(
                        f'type {type_name} was registered with another definition text; '
                        'use one definition per type'
                    )
            metadata = {'offered_qos_profiles': qos_yaml}
            if type_description_hash:
                metadata['topic_type_hash'] = type_description_hash
            channel_id = self._writer.register_channel(
                topic=name,
                message_encoding=MESSAGE_ENCODING,
                schema_id=schema_id,
                metadata=metadata,
            )
            topic = _Topic(name, type_name, channel_id, qos_yaml, profiles, type_description_hash)
            self._topics[name] = topic
            self._by_channel[channel_id] = topic
            return channel_id

    def write(
        self,
        channel_or_topic: int | str,
        log_time_ns: int,
        data: bytes | bytearray | memoryview,
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one CDR-serialized message.

        ``log_time_ns`` is rosbag2's receive time (ns); ``publish_time_ns`` defaults to it.
        Sequence numbers count per channel from 1.
        """
        with self._lock:
            self._check_open()
            topic = (
                self._topics.get(channel_or_topic)
                if isinstance(channel_or_topic, str)
                else self._by_channel.get(channel_or_topic)
            )
            if topic is None:
                raise BagError(
                    f'unknown topic or channel {channel_or_topic!r}; '
                    'call add_topic() before write()'
                )
            if publish_time_ns is None:
                publish_time_ns = log_time_ns
            for label, t in (('log time', log_time_ns), ('publish time', publish_time_ns)):
                if isinstance(t, bool) or not isinstance(t, int) or not 0 <= t < 2**64:
                    raise BagError(
                        f'{label} {t!r} on {topic.name} is not a uint64 nanosecond count'
                    )
            pos = self._out.tell()
            try:
                self._writer.add_message(
                    channel_id=topic.channel_id,
                    log_time=log_time_ns,
                    data=bytes(data),
                    publish_time=publish_time_ns,
                    sequence=topic.next_sequence,
                )
            except OSError as exc:
                raise self._fail_locked(exc) from None
            topic.next_sequence += 1
            topic.message_count += 1
            self._message_count += 1
            if self._start_ns is None or log_time_ns < self._start_ns:
                self._start_ns = log_time_ns
            if self._end_ns is None or log_time_ns > self._end_ns:
                self._end_ns = log_time_ns
            if self._out.tell() != pos:
                # a chunk full by size was written (it holds this message): a durable point
                self._mark_durable()
            if (
                self._flush_interval_s is not None
                and time.monotonic() - self._last_flush >= self._flush_interval_s
            ):
                self._flush_locked()

    def flush(self) -> None:
        """End the current chunk and hand it to the OS (fsync too if ``fsync=True``)."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def _flush_locked(self) -> None:
        try:
            self._writer.flush()
            if self._fsync:
                self._out.fsync()
        except OSError as exc:
            raise self._fail_locked(exc) from None
        self._last_flush = time.monotonic()
        self._mark_durable()

    def _mark_durable(self) -> None:
        """Remember the file's end as the end of its last complete chunk, with its counts."""
        self._durable = _Durable(
            self._out.tell(),
            {name: t.message_count for name, t in self._topics.items()},
            self._message_count,
            self._start_ns,
            self._end_ns,
            writer_state(self._writer),
        )

    def _fail_locked(self, cause: OSError) -> BagWriteError:
        """Finalise the bag as far as possible after a failed write (see "Write failures")."""
        if self._failure is not None:
            return self._failure
        self._closed = True
        durable = self._durable
        # the counts of what the file keeps: the complete chunks
        for name, t in self._topics.items():
            t.message_count = durable.topic_counts.get(name, 0)
        self._message_count = durable.message_count
        self._start_ns, self._end_ns = durable.start_ns, durable.end_ns
        ending = 'none'
        try:
            self._out.truncate(durable.pos)
            for attempt in ('summary', 'index', 'footer'):
                try:
                    self._finish_after_failure(attempt, durable)
                    ending = attempt
                    break
                except OSError:
                    self._out.truncate(durable.pos)   # no partial ending left behind
        except OSError:
            pass   # cannot even cut the file: readers stop at the partial record
        finally:
            self._out.close()
        metadata = False
        try:
            self._write_metadata_file()
            metadata = True
        except OSError:
            pass
        self._failure = BagWriteError(self.mcap_path, cause, durable.message_count, ending,
                                      metadata)
        return self._failure

    def _finish_after_failure(self, ending: str, durable: _Durable) -> None:
        """Write one ending of the module's "Write failures" after the last complete chunk."""
        if ending == 'footer':
            crc = durable.mcap_state[-1] if durable.mcap_state is not None else 0
            self._out.write(_end_without_summary(crc))
        else:
            if durable.mcap_state is None:
                raise OSError(errno_codes.ENOTSUP, 'mcap writer state unavailable')
            restore_state(self._writer, durable.mcap_state)
            if ending == 'summary':
                self._writer.add_metadata(
                    'rosbag2', {'serialized_metadata': dump_metadata_yaml(self.metadata())}
                )
            else:   # the index alone: schemas and channels stay in the chunks
                summary_without_repeats(self._writer)
            self._writer.finish()
        self._out.fsync()

    def write_metadata(self) -> None:
        """Flush, then (re)write metadata.yaml atomically with the counts written so far."""
        with self._lock:
            self._check_open()
            self._flush_locked()
            try:
                self._write_metadata_file()
            except OSError as exc:
                raise BagError(
                    f'cannot write {self.metadata_path}: {exc.strerror or exc}'
                    f'{f" (errno {exc.errno})" if exc.errno is not None else ""}; the bag '
                    'file is unaffected and still open; free disk space and call it again'
                ) from None

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (idempotent).

        The file gets the rosbag2 metadata record, the data end, the summary and the footer.
        """
        with self._lock:
            if self._closed:
                return
            self._flush_locked()
            self._closed = True
            try:
                self._writer.add_metadata(
                    'rosbag2', {'serialized_metadata': dump_metadata_yaml(self.metadata())}
                )
                self._writer.finish()
                self._out.fsync()
            except OSError as exc:
                raise self._fail_locked(exc) from None
            self._out.close()
            try:
                self._write_metadata_file()
            except OSError as exc:
                raise BagWriteError(self.metadata_path, exc, self._message_count, 'summary',
                                    False) from None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """Whether the bag has been closed (or finished after a failed write)."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._message_count

    def _check_open(self) -> None:
        if self._failure is not None:
            raise self._failure
        if self._closed:
            raise BagError(
                f'bag {self.bag_dir} is closed; open a new BagWriter on a new directory'
            )

    # -- metadata -------------------------------------------------------------------------------

    def metadata(self) -> dict[str, Any]:
        """Return the ``rosbag2_bagfile_information`` mapping (version 9) written so far."""
        with self._lock:
            count = self._message_count
            start = self._start_ns if count else TIME_MAX_NS
            duration = (self._end_ns - self._start_ns) \
                if count and self._end_ns is not None and self._start_ns is not None else 0
            topics = [
                {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.type_name,
                        'serialization_format': MESSAGE_ENCODING,
                        'offered_qos_profiles': [p.to_dict() for p in t.qos_profiles],
                        'type_description_hash': t.type_description_hash,
                    },
                    'message_count': t.message_count,
                }
                for t in self._topics.values()
            ]
            return {
                'version': METADATA_VERSION,
                'storage_identifier': STORAGE_ID,
                'duration': {'nanoseconds': duration},
                'starting_time': {'nanoseconds_since_epoch': start},
                'message_count': count,
                'topics_with_message_count': topics,
                'compression_format': '',
                'compression_mode': '',
                'relative_file_paths': [self.file_name],
                'files': [
                    {
                        'path': self.file_name,
                        'starting_time': {'nanoseconds_since_epoch': start},
                        'duration': {'nanoseconds': duration},
                        'message_count': count,
                    }
                ],
                'custom_data': dict(self.custom_data) if self.custom_data else None,
                'ros_distro': ROS_DISTRO,
            }

    def _write_metadata_file(self) -> None:
        text = dump_metadata_yaml({'rosbag2_bagfile_information': self.metadata()})
        tmp = self.metadata_path.with_name(METADATA_FILENAME + '.tmp')
        try:
            with open(tmp, 'w', encoding='utf-8') as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.metadata_path)
        except OSError:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise



"""Reading a bag's summary (topics, counts, times), also of a truncated file."""

from __future__ import annotations

import dataclasses
import io
import os
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

from .errors import BagError
from .metadata import (
    MCAP_MAGIC,
    MESSAGE_ENCODING,
    METADATA_FILENAME,
    STORAGE_ID,
    load_yaml_text,
)

# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class TopicSummary:
    """One topic of a :class:`BagSummary`: name, type, counts and offered QoS."""

    name: str
    type: str
    message_count: int
    serialization_format: str = MESSAGE_ENCODING
    offered_qos_profiles: str = ''
    type_description_hash: str = ''


@dataclasses.dataclass
class BagSummary:
    """What :func:`read_bag_summary` found.

    Counts and times come from the .mcap files (their summary, or a scan of every complete
    chunk when ``truncated``); ``notes`` lists disagreements with metadata.yaml and scan
    stops.
    """

    path: Path
    storage_identifier: str
    files: list[Path]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    duration_ns: int
    topics: dict[str, TopicSummary]
    compression: str
    truncated: bool
    has_metadata_yaml: bool
    ros_distro: str | None = None
    notes: list[str] = dataclasses.field(default_factory=list)


class ChunkScan:
    """Sequential, error-tolerant pass over one MCAP file (no index needed)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.compressions: set[str] = set()
        self.truncated = False
        self.stop_reason = ''

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Yield ``(schema, channel, message)`` of every complete chunk and loose record."""
        with open(self.path, 'rb') as f:
            size = os.fstat(f.fileno()).st_size
            if f.read(8) != MCAP_MAGIC:
                raise BagError(
                    f'{self.path} is not an MCAP file (bad magic); '
                    'remove it from the bag or point at another bag'
                )
            while True:
                head = f.read(9)
                if len(head) < 9:
                    self._stop(f'file ends at byte {f.tell()} without an MCAP footer')
                    return
                opcode, length = struct.unpack('<BQ', head)
                if length > size - f.tell():
                    self._stop(f'record at byte {f.tell() - 9} is cut off')
                    return
                body = f.read(length)
                if len(body) < length:
                    self._stop(f'record at byte {f.tell() - 9 - len(body)} is cut off')
                    return
                try:
                    records = self._parse(opcode, body)
                except Exception as exc:  # corrupt record: keep what came before
                    self._stop(f'unreadable record at byte {f.tell() - 9 - length}: {exc}')
                    return
                if records is None:  # footer
                    return
                for rec in records:
                    if isinstance(rec, Schema):
                        self.schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        self.channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        channel = self.channels.get(rec.channel_id)
                        if channel is not None:
                            yield self.schemas.get(channel.schema_id), channel, rec

    def _stop(self, reason: str) -> None:
        self.truncated = True
        self.stop_reason = reason

    def _parse(self, opcode: int, body: bytes) -> list[Any] | None:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            chunk = Chunk.read(stream)
            self.compressions.add(chunk.compression)
            return breakup_chunk(chunk, validate_crc=True)
        if opcode == Opcode.SCHEMA:
            return [Schema.read(stream)]
        if opcode == Opcode.CHANNEL:
            return [Channel.read(stream)]
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, len(body))]
        if opcode == Opcode.FOOTER:
            return None
        return []


def resolve_bag(bag_dir: str | os.PathLike) -> tuple[Path, list[Path], dict[str, Any] | None]:
    """Return the bag directory, its MCAP files in order and its metadata.yaml mapping (or None)."""
    root = Path(bag_dir)
    if not root.exists():
        raise BagError(
            f'bag {root} does not exist; '
            'pass a bag directory (metadata.yaml and *.mcap) or an .mcap file'
        )
    if root.is_file():
        return root, [root], None
    info: dict[str, Any] | None = None
    md_path = root / METADATA_FILENAME
    if md_path.is_file():
        try:
            loaded = load_yaml_text(md_path.read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise BagError(
                f'{md_path} is not readable YAML ({" ".join(str(exc).split())[:200]}); '
                'restore it or delete it to read the .mcap files alone'
            ) from None
        info = loaded.get('rosbag2_bagfile_information') if isinstance(loaded, dict) else None
        if not isinstance(info, dict):
            raise BagError(
                f'{md_path} has no rosbag2_bagfile_information mapping; '
                'restore it or delete it to read the .mcap files alone'
            )
        storage = info.get('storage_identifier', STORAGE_ID)
        if storage != STORAGE_ID:
            raise BagError(
                f'{root} uses storage {storage!r}; '
                'only mcap bags are supported (convert it with ros2 bag convert)'
            )
    files: list[Path] = []
    if info is not None and info.get('relative_file_paths'):
        if not isinstance(info['relative_file_paths'], list):
            raise BagError(
                f'{md_path}: relative_file_paths is {info["relative_file_paths"]!r}, not a '
                'list of file names; restore it or delete metadata.yaml'
            )
        for rel in info['relative_file_paths']:
            p = root / Path(str(rel)).name
            if not p.is_file():
                raise BagError(
                    f'{md_path} lists {p.name}, which is missing from {root}; '
                    'restore the file or delete metadata.yaml'
                )
            files.append(p)
    else:
        files = sorted(root.glob('*.mcap'))
    if not files:
        if info is None:
            raise BagError(
                f'{root} holds neither metadata.yaml nor any .mcap file; point at a bag directory'
            )
        raise BagError(
            f'{md_path} lists no files and {root} holds no .mcap file; '
            'restore the .mcap file of this bag'
        )
    return root, files, info


def file_summary(path: Path) -> Any | None:
    """Return the MCAP summary with statistics, channels and chunk indexes, or None.

    None means the file has no summary; the callers scan the file then.
    """
    try:
        with open(path, 'rb') as f:
            if f.read(8) != MCAP_MAGIC:
                raise BagError(
                    f'{path} is not an MCAP file (bad magic); '
                    'remove it from the bag or point at another bag'
                )
            f.seek(-8, io.SEEK_END)
            if f.read(8) != MCAP_MAGIC:
                return None
            f.seek(0)
            summary = make_reader(f).get_summary()
    except BagError:
        raise
    except Exception:
        return None
    if summary is None or summary.statistics is None:
        return None
    if summary.statistics.channel_count and not summary.channels:
        return None   # an index without channels (a bag finished after a write failure)
    return summary


def read_bag_summary(bag_dir: str | os.PathLike) -> BagSummary:
    """Summarize a bag directory (or a bare .mcap file) without ROS.

    Never raises on a truncated file (``truncated=True``, counts of the complete chunks);
    raises :class:`BagError` for a missing path, a directory without bag files, a non-MCAP
    file.
    """
    root, files, info = resolve_bag(bag_dir)
    topics: dict[str, TopicSummary] = {}
    notes: list[str] = []
    compressions: set[str] = set()
    truncated = False
    total = 0
    start: int | None = None
    end: int | None = None

    def topic_for(channel: Channel, schema: Schema | None) -> TopicSummary:
        t = topics.get(channel.topic)
        if t is None:
            t = TopicSummary(
                name=channel.topic,
                type=schema.name if schema is not None else '',
                message_count=0,
                serialization_format=channel.message_encoding,
                offered_qos_profiles=channel.metadata.get('offered_qos_profiles', ''),
                type_description_hash=channel.metadata.get('topic_type_hash', ''),
            )
            topics[channel.topic] = t
        return t

    for path in files:
        summary = file_summary(path)
        if summary is not None:
            stats = summary.statistics
            for cid, channel in summary.channels.items():
                t = topic_for(channel, summary.schemas.get(channel.schema_id))
                t.message_count += stats.channel_message_counts.get(cid, 0)
            compressions.update(ci.compression for ci in summary.chunk_indexes)
            total += stats.message_count
            if stats.message_count:
                start = (
                    stats.message_start_time
                    if start is None
                    else min(start, stats.message_start_time)
                )
                end = stats.message_end_time if end is None else max(end, stats.message_end_time)
            continue
        scan = ChunkScan(path)
        for schema, channel, message in scan.messages():
            topic_for(channel, schema).message_count += 1
            total += 1
            start = message.log_time if start is None else min(start, message.log_time)
            end = message.log_time if end is None else max(end, message.log_time)
        for channel in scan.channels.values():
            topic_for(channel, scan.schemas.get(channel.schema_id))
        compressions.update(scan.compressions)
        if scan.truncated:
            truncated = True
            notes.append(
                f'{path.name}: {scan.stop_reason}; counted the messages of every complete chunk'
            )
        else:
            notes.append(f'{path.name}: no summary; counted by a full scan')

    ros_distro = None
    if info is not None:
        ros_distro = info.get('ros_distro')
        for entry in info.get('topics_with_message_count') or []:
            try:
                md = entry['topic_metadata']
                name, typ, count = md['name'], md['type'], int(entry.get('message_count', 0))
                if not isinstance(name, str) or not isinstance(typ, str):
                    raise TypeError('a topic name and type are strings')
            except (KeyError, TypeError, ValueError, OverflowError):
                notes.append('metadata.yaml has a malformed topics_with_message_count entry')
                continue
            known = topics.get(name)
            if known is None:
                topics[name] = TopicSummary(
                    name=name,
                    type=typ,
                    message_count=0,
                    serialization_format=md.get('serialization_format', MESSAGE_ENCODING),
                    type_description_hash=md.get('type_description_hash', '') or '',
                )
                if count:
                    notes.append(
                        f'metadata.yaml counts {count} messages on {name}; '
                        'the .mcap files hold none'
                    )
            elif known.message_count != count:
                notes.append(
                    f'metadata.yaml counts {count} messages on {name}; '
                    f'the .mcap files hold {known.message_count}'
                )
        md_count = info.get('message_count')
        if isinstance(md_count, int) and md_count != total:
            notes.append(
                f'metadata.yaml counts {md_count} messages in all; the .mcap files hold {total}'
            )

    names = sorted(c for c in compressions if c)
    return BagSummary(
        path=root,
        storage_identifier=(info or {}).get('storage_identifier', STORAGE_ID),
        files=files,
        message_count=total,
        start_ns=start,
        end_ns=end,
        duration_ns=(end - start) if start is not None and end is not None else 0,
        topics=topics,
        compression=','.join(names) if names else 'none',
        truncated=truncated,
        has_metadata_yaml=info is not None,
        ros_distro=ros_distro,
        notes=notes,
    )


def resolve_bag_arg(path: str) -> Path:
    """Return a bag path as given, or ``DIR/bag`` when DIR is a run directory of ``vswt run``."""
    p = Path(path)
    if p.is_dir() and not (p / METADATA_FILENAME).exists() \
            and not any(p.glob('*.mcap')) and (p / 'bag').is_dir():
        return p / 'bag'
    return p

"""rosbag2 (ROS 2 Jazzy) bags in MCAP storage, written and read without ROS.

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

import copy
import dataclasses
import datetime
import errno as errno_codes
import heapq
import io
import os
import re
import struct
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import yaml
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

__all__ = [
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
]

METADATA_FILENAME = 'metadata.yaml'
METADATA_VERSION = 9
STORAGE_ID = 'mcap'
ROS_DISTRO = 'jazzy'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
PROFILE = 'ros2'
LIBRARY = f'vswt_bringup.bag; {LIBRARY_IDENTIFIER}'
DEFAULT_CHUNK_SIZE = 256 * 1024
DEFAULT_FLUSH_INTERVAL_S = 1.0

#: RMW_DURATION_INFINITE ({sec: 9223372036, nsec: 854775807}) in nanoseconds (INT64_MAX).
DURATION_INFINITE_NS = 2**63 - 1
_TIME_MAX_NS = 2**63 - 1  # rosbag2's starting_time of a bag without messages
_MCAP_MAGIC = b'\x89MCAP0\r\n'


class BagError(Exception):
    """A bag cannot be written or read; the message names the problem and the fix."""


class BagWriteError(BagError):
    """Writing a bag's file failed mid-recording (disk full, file size limit, I/O error).

    Parameters
    ----------
    path : Path
        The file that could not be written.
    cause : OSError
        The error of the failed write.
    kept_messages : int
        Messages of the complete chunks that stay in the bag.
    ending : {'summary', 'index', 'footer', 'none'}
        How the MCAP file ends after the failure (see the module's "Write failures").
    metadata_written : bool
        True if metadata.yaml was written for the kept messages.

    Attributes
    ----------
    errno, strerror : int, str
        Those of ``cause``.
    footer_written : bool
        True if the file ends with a valid MCAP footer (``ending != 'none'``).
    """

    ENDINGS = {
        'summary': 'finished',
        'index': 'finished with a chunk index only',
        'footer': 'finished without summary',
        'none': 'cut after its last complete chunk, without footer',
    }

    def __init__(self, path: Path, cause: OSError, kept_messages: int, ending: str,
                 metadata_written: bool) -> None:
        self.path = Path(path)
        self.cause = cause
        self.errno = cause.errno
        self.strerror = cause.strerror or str(cause)
        self.kept_messages = kept_messages
        self.ending = ending
        self.footer_written = ending != 'none'
        self.metadata_written = metadata_written
        kept = self.ENDINGS[ending]
        kept += ', with metadata.yaml' if metadata_written else ', without metadata.yaml'
        if self.errno == errno_codes.EFBIG:
            fix = 'raise the file size limit (ulimit -f) or record a shorter run'
        elif self.errno in (errno_codes.ENOSPC, errno_codes.EDQUOT):
            fix = 'free disk space or record to another file system'
        else:
            fix = 'check the disk and record again'
        code = f' (errno {self.errno})' if self.errno is not None else ''
        super().__init__(
            f'cannot write {self.path}: {self.strerror}{code}; the bag keeps the '
            f'{kept_messages} messages written before ({kept}); {fix}'
        )


# --------------------------------------------------------------------------------------------
# Message definitions (rosbag2_cpp LocalMessageDefinitionSource, .msg format)
# --------------------------------------------------------------------------------------------

# Same patterns as rosbag2_cpp/src/rosbag2_cpp/message_definitions/
# local_message_definition_source.cpp (Jazzy).
_PACKAGE_TYPENAME_RE = re.compile(r'^([a-zA-Z0-9_]+)/(?:msg/)?([a-zA-Z0-9_]+)$')
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
# rosbag2's list plus "wstring" (rosbag2 would look for a package-local "wstring" message and
# give up on the .msg form); bounded strings "string<=N" never match the field-type pattern.
_PRIMITIVE_TYPES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)
_DELIMITER = '=' * 80 + '\n'
_MAX_RECURSION_DEPTH = 50


def _default_search_dirs() -> list[str]:
    dirs = [d for d in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if d]
    if sys.prefix not in dirs:
        dirs.append(sys.prefix)
    return dirs


def _normalize_search_dirs(
    search_dirs: str | os.PathLike | Iterable[str | os.PathLike] | None,
) -> list[Path]:
    if search_dirs is None:
        return [Path(d) for d in _default_search_dirs()]
    if isinstance(search_dirs, (str, os.PathLike)):
        return [Path(d) for d in str(search_dirs).split(os.pathsep) if d]
    return [Path(d) for d in search_dirs]


def message_definition(
    type_name: str,
    search_dirs: str | os.PathLike | Iterable[str | os.PathLike] | None = None,
) -> str:
    """Return the rosbag2 ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``).

    The text is the root ``.msg`` file, then for each non-builtin dependency (recursively,
    each type once, depth first, the dependencies of a type in sorted order) a line of 80
    ``=``, a line ``MSG: pkg/Type`` and that type's ``.msg`` text, exactly as rosbag2's
    LocalMessageDefinitionSource builds it (file texts are used verbatim).

    ``.msg`` files are looked up as ``<dir>/share/<pkg>/msg/<Type>.msg`` for each dir in
    ``search_dirs`` in order (a list, or an ``os.pathsep``-separated string such as
    AMENT_PREFIX_PATH; default: AMENT_PREFIX_PATH, then ``sys.prefix``). Field types
    ``pkg/Type``, ``Type`` (same package) and arrays are followed; a bare ``Header`` means
    ``std_msgs/Header`` unless the package has its own Header.msg (rosbag2 would look only in
    the package).
    """
    dirs = _normalize_search_dirs(search_dirs)
    specs: dict[str, tuple[str, list[str]]] = {}

    def find_file(pkg: str, typ: str) -> Path | None:
        for d in dirs:
            p = d / 'share' / pkg / 'msg' / f'{typ}.msg'
            if p.is_file():
                return p
        return None

    def split(name: str) -> tuple[str, str]:
        m = _PACKAGE_TYPENAME_RE.match(name)
        if not m:
            raise BagError(
                f'message type name {name!r} is not of the form pkg/msg/Type; pass e.g. '
                "'std_msgs/msg/String'"
            )
        return m.group(1), m.group(2)

    def load(name: str) -> tuple[str, list[str]]:
        if name in specs:
            return specs[name]
        pkg, typ = split(name)
        path = find_file(pkg, typ)
        if path is None:
            where = ', '.join(str(d) for d in dirs) or '(no directories)'
            raise BagError(
                f'no definition for {name}: share/{pkg}/msg/{typ}.msg is under none of {where}; '
                f'install the package that provides {pkg} or add its prefix to the search dirs '
                '(AMENT_PREFIX_PATH)'
            )
        text = path.read_bytes().decode('utf-8')
        deps: set[str] = set()
        for m in _MSG_FIELD_TYPE_RE.finditer(text):
            ftype = m.group(1)
            if ftype in _PRIMITIVE_TYPES:
                continue
            if '/' not in ftype:
                if ftype == 'Header' and find_file(pkg, 'Header') is None:
                    ftype = 'std_msgs/Header'
                else:
                    ftype = f'{pkg}/{ftype}'
            else:
                dm = _PACKAGE_TYPENAME_RE.match(ftype)
                if dm:  # "pkg/msg/Type" -> "pkg/Type" (the form rosbag2 names in MSG: lines)
                    ftype = f'{dm.group(1)}/{dm.group(2)}'
            deps.add(ftype)
        specs[name] = (text, sorted(deps))
        return specs[name]

    seen: set[str] = set()

    def append_recursive(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(
                f'reached the maximum recursion depth resolving {type_name}; check its .msg '
                'files for a dependency cycle'
            )
        text, deps = load(name)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append('\n' + _DELIMITER + f'MSG: {dep}\n')
                parts.append(append_recursive(dep, depth - 1))
        return ''.join(parts)

    split(type_name)
    return append_recursive(type_name, _MAX_RECURSION_DEPTH)


# --------------------------------------------------------------------------------------------
# QoS profiles (rosbag2_storage qos.cpp, metadata version 9)
# --------------------------------------------------------------------------------------------

# rmw enum values (rmw/types.h, Jazzy) -> strings of rmw/qos_string_conversions.c; rosbag2
# writes "unknown" for the UNKNOWN values. rclpy's policy enums carry the same integer values.
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {
    0: 'system_default',
    1: 'reliable',
    2: 'best_effort',
    3: 'unknown',
    4: 'best_available',
}
_DURABILITY = {
    0: 'system_default',
    1: 'transient_local',
    2: 'volatile',
    3: 'unknown',
    4: 'best_available',
}
_LIVELINESS = {
    0: 'system_default',
    1: 'automatic',
    3: 'manual_by_topic',
    4: 'unknown',
    5: 'best_available',
}
_QOS_KEYS = (
    'history',
    'depth',
    'reliability',
    'durability',
    'deadline',
    'lifespan',
    'liveliness',
    'liveliness_lease_duration',
    'avoid_ros_namespace_conventions',
)


def _policy(value: Any, table: Mapping[int, str], field: str) -> str:
    names = set(table.values())
    if isinstance(value, str):
        s = value.strip().lower()
        if s in names:
            return s
    elif isinstance(value, bool):
        pass
    elif isinstance(value, int):  # plain int or IntEnum (rclpy policies)
        if value in table:
            return table[value]
    else:
        v = getattr(value, 'value', None)
        if isinstance(v, int) and not isinstance(v, bool) and v in table:
            return table[v]
        name = getattr(value, 'name', None)
        if isinstance(name, str) and name.lower() in names:
            return name.lower()
    raise ValueError(
        f'QoS {field} {value!r} is not one of {sorted(names)} (or their rmw integer values)'
    )


def _duration_ns(value: Any, field: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f'QoS {field} {value!r} is not a duration')
    if isinstance(value, int):
        ns = value
    elif isinstance(value, Mapping):
        try:
            ns = int(value['sec']) * 10**9 + int(value['nsec'])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f'QoS {field} {value!r} is not a {{sec, nsec}} mapping') from None
    elif isinstance(value, datetime.timedelta):
        ns = (value.days * 86400 + value.seconds) * 10**9 + value.microseconds * 1000
    elif isinstance(getattr(value, 'nanoseconds', None), int):  # rclpy.duration.Duration
        ns = value.nanoseconds
    elif hasattr(value, 'sec') and hasattr(value, 'nsec'):  # rmw_time_t-like
        ns = int(value.sec) * 10**9 + int(value.nsec)
    else:
        raise ValueError(
            f'QoS {field} {value!r} is not a duration (int ns, {{sec, nsec}}, .nanoseconds)'
        )
    if ns < 0:
        raise ValueError(f'QoS {field} {value!r} is negative')
    return ns


@dataclasses.dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 stores it.

    Policies are the rmw strings (``keep_last``, ``reliable``, ``transient_local``, ...);
    durations are integer nanoseconds (0 = unspecified, :data:`DURATION_INFINITE_NS` =
    infinite). The defaults are rclpy's ``QoSProfile(depth=10)``.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: int = 0
    lifespan: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, 'history', _policy(self.history, _HISTORY, 'history'))
        object.__setattr__(
            self, 'reliability', _policy(self.reliability, _RELIABILITY, 'reliability')
        )
        object.__setattr__(self, 'durability', _policy(self.durability, _DURABILITY, 'durability'))
        object.__setattr__(self, 'liveliness', _policy(self.liveliness, _LIVELINESS, 'liveliness'))
        for f in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            object.__setattr__(self, f, _duration_ns(getattr(self, f), f))
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f'QoS depth {self.depth!r} is not a non-negative integer')
        if not isinstance(self.avoid_ros_namespace_conventions, bool):
            raise ValueError(
                f'QoS avoid_ros_namespace_conventions {self.avoid_ros_namespace_conventions!r} is '
                'not a bool'
            )

    @classmethod
    def from_any(cls, obj: Any) -> 'QosProfile':
        """Build a profile from a QosProfile, a mapping, or an rclpy-like QoSProfile.

        The mapping holds (a subset of) the nine keys; an rclpy-QoSProfile-like object is
        converted by :func:`qos_profile_from_rclpy`.
        """
        if isinstance(obj, QosProfile):
            return obj
        if isinstance(obj, Mapping):
            unknown = set(obj) - set(_QOS_KEYS)
            if unknown:
                raise ValueError(f'unknown QoS keys {sorted(unknown)}; known: {list(_QOS_KEYS)}')
            return cls(**dict(obj))
        return qos_profile_from_rclpy(obj)

    def to_dict(self) -> dict[str, Any]:
        """Return the rosbag2 version 9 mapping (policies as strings, durations {sec, nsec})."""

        def dur(ns: int) -> dict[str, int]:
            return {'sec': ns // 10**9, 'nsec': ns % 10**9}

        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': dur(self.deadline),
            'lifespan': dur(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': dur(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def qos_profile_from_rclpy(qos: Any) -> QosProfile:
    """Convert an rclpy ``QoSProfile`` (or alike) without importing rclpy.

    Anything with the same attribute names works: policies may be enums (``.value`` /
    ``.name``), ints or strings, durations objects with ``.nanoseconds`` (rclpy Duration),
    ints (ns) or ``{sec, nsec}``.
    """
    try:
        values = {k: getattr(qos, k) for k in _QOS_KEYS}
    except AttributeError as exc:
        raise ValueError(f'{qos!r} is not QoSProfile-like: {exc}') from None
    values['depth'] = int(values['depth'])
    values['avoid_ros_namespace_conventions'] = bool(values['avoid_ros_namespace_conventions'])
    return QosProfile(**values)


def qos_profiles_yaml(profiles: Iterable[Any]) -> str:
    """Return the ``offered_qos_profiles`` text rosbag2 Jazzy writes into channel metadata.

    ``profiles`` holds :class:`QosProfile` objects, plain dicts with the keys history, depth,
    reliability, durability, deadline, lifespan, liveliness, liveliness_lease_duration,
    avoid_ros_namespace_conventions (durations as int ns or {sec, nsec}), or rclpy QoSProfile-
    like objects. The text is byte for byte yaml-cpp's ``YAML::Dump`` of the version-9
    sequence: block style, two-space indents, no trailing newline, ``[]`` when empty.
    """
    items = [QosProfile.from_any(p).to_dict() for p in profiles]
    if not items:
        return '[]'
    lines: list[str] = []
    for d in items:
        first = True
        for key in _QOS_KEYS:
            lead = '- ' if first else '  '
            first = False
            value = d[key]
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.append(f'    sec: {value["sec"]}')
                lines.append(f'    nsec: {value["nsec"]}')
            elif isinstance(value, bool):
                lines.append(f'{lead}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return '\n'.join(lines)


def parse_qos_profiles_yaml(text: str | Sequence[Any]) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` as found in channel metadata or metadata.yaml.

    Version 9 strings or versions 4-8 integers; a YAML text or an already loaded sequence.
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f'offered_qos_profiles is not valid YAML: {exc}') from None
    else:
        data = text
    if data is None:
        return []
    if not isinstance(data, list):
        raise ValueError(f'offered_qos_profiles is not a YAML sequence: {data!r}')
    return [QosProfile.from_any(item) for item in data]


# --------------------------------------------------------------------------------------------
# YAML emission for metadata.yaml (close to yaml-cpp's layout; any YAML reader agrees)
# --------------------------------------------------------------------------------------------


class _MetadataDumper(yaml.SafeDumper):
    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:  # noqa: D102
        return super().increase_indent(flow, False)


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.ScalarNode:
    if data == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', '', style='"')
    return dumper.represent_scalar('tag:yaml.org,2002:str', data)


def _represent_none(dumper: yaml.SafeDumper, data: None) -> yaml.ScalarNode:
    return dumper.represent_scalar('tag:yaml.org,2002:null', '~')


_MetadataDumper.add_representer(str, _represent_str)
_MetadataDumper.add_representer(type(None), _represent_none)


def _dump_yaml(data: Any) -> str:
    return yaml.dump(
        data,
        Dumper=_MetadataDumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=True,
        width=2**31 - 1,
    )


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


def _mcap_state(writer: Writer) -> tuple | None:
    """Return the summary state of an mcap 1.6 Writer (None if this mcap version lacks it)."""
    try:
        stats = writer._Writer__statistics
        return (
            dataclasses.replace(stats,
                                channel_message_counts=copy.copy(stats.channel_message_counts)),
            len(writer._Writer__chunk_indices),
            len(writer._Writer__metadata_indexes),
            len(writer._Writer__attachment_indexes),
            len(writer._Writer__summary_offsets),
            writer._Writer__data_section_crc,
        )
    except AttributeError:
        return None


def _restore_mcap_state(writer: Writer, state: tuple) -> None:
    """Put an mcap Writer back to ``state``, dropping the records it had not written yet."""
    stats, chunks, metadata, attachments, offsets, crc = state
    stats = dataclasses.replace(stats,
                                channel_message_counts=copy.copy(stats.channel_message_counts))
    # schemas and channels registered since stay in the summary (without messages)
    stats.schema_count = len(writer._Writer__schemas)
    stats.channel_count = len(writer._Writer__channels)
    writer._Writer__statistics = stats
    del writer._Writer__chunk_indices[chunks:]
    del writer._Writer__metadata_indexes[metadata:]
    del writer._Writer__attachment_indexes[attachments:]
    del writer._Writer__summary_offsets[offsets:]
    writer._Writer__data_section_crc = crc
    writer._Writer__record_builder.end()
    if writer._Writer__chunk_builder is not None:
        writer._Writer__chunk_builder.reset()


def _end_without_summary(data_section_crc: int) -> bytes:
    """Build the data end, a footer without summary and the closing magic (50 bytes)."""
    builder = RecordBuilder()
    DataEnd(data_section_crc).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return builder.end() + _MCAP_MAGIC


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
            self._out,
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
        self._durable = _Durable(self._out.tell(), {}, 0, None, None, _mcap_state(self._writer))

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
            _mcap_state(self._writer),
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
            _restore_mcap_state(self._writer, durable.mcap_state)
            if ending == 'summary':
                self._writer.add_metadata(
                    'rosbag2', {'serialized_metadata': _dump_yaml(self.metadata())}
                )
            else:   # the index alone: schemas and channels stay in the chunks
                self._writer._Writer__repeat_schemas = False
                self._writer._Writer__repeat_channels = False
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
                    'rosbag2', {'serialized_metadata': _dump_yaml(self.metadata())}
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

    def __enter__(self) -> 'BagWriter':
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
            start = self._start_ns if count else _TIME_MAX_NS
            duration = (self._end_ns - self._start_ns) if count else 0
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
        text = _dump_yaml({'rosbag2_bagfile_information': self.metadata()})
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


class _Scan:
    """Sequential, error-tolerant pass over one MCAP file (no index needed)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.compressions: set[str] = set()
        self.truncated = False
        self.stop_reason = ''

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        with open(self.path, 'rb') as f:
            size = os.fstat(f.fileno()).st_size
            if f.read(8) != _MCAP_MAGIC:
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


def _resolve_bag(bag_dir: str | os.PathLike) -> tuple[Path, list[Path], dict[str, Any] | None]:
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
            loaded = yaml.safe_load(md_path.read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise BagError(
                f'{md_path} is not readable YAML ({exc}); '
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


def _summary_of(path: Path) -> Any | None:
    """Return the MCAP summary with statistics, channels and chunk indexes, or None.

    None means the file has no summary; the callers scan the file then.
    """
    try:
        with open(path, 'rb') as f:
            if f.read(8) != _MCAP_MAGIC:
                raise BagError(
                    f'{path} is not an MCAP file (bad magic); '
                    'remove it from the bag or point at another bag'
                )
            f.seek(-8, io.SEEK_END)
            if f.read(8) != _MCAP_MAGIC:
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
    root, files, info = _resolve_bag(bag_dir)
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
        summary = _summary_of(path)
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
        scan = _Scan(path)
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
            except (KeyError, TypeError, ValueError):
                notes.append('metadata.yaml has a malformed topics_with_message_count entry')
                continue
            t = topics.get(name)
            if t is None:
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
            elif t.message_count != count:
                notes.append(
                    f'metadata.yaml counts {count} messages on {name}; '
                    f'the .mcap files hold {t.message_count}'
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


def _topic_filter(topics: str | Iterable[str] | None) -> set[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        return {topics}
    return set(topics)


def _file_records(
    path: Path, wanted: set[str] | None
) -> Iterator[tuple[int, Schema | None, Channel, Message]]:
    """(log_time, schema, channel, message) of one file in log-time order."""
    summary = _summary_of(path)
    if summary is not None and summary.chunk_indexes:
        with open(path, 'rb') as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(
                topics=sorted(wanted) if wanted is not None else None, log_time_order=True
            ):
                yield message.log_time, schema, channel, message
        return
    # No index (killed writer, or an unchunked file): scan, then sort (holds the file's
    # messages in memory).
    records = [
        (m.log_time, s, c, m)
        for s, c, m in _Scan(path).messages()
        if wanted is None or c.topic in wanted
    ]
    records.sort(key=lambda r: r[0])
    yield from records


def _iter_records(
    bag_dir: str | os.PathLike, topics: str | Iterable[str] | None
) -> Iterator[tuple[int, int, Schema | None, Channel, Message]]:
    _, files, _ = _resolve_bag(bag_dir)
    wanted = _topic_filter(topics)
    streams = [
        ((r[0], i, r[1], r[2], r[3]) for r in _file_records(path, wanted))
        for i, path in enumerate(files)
    ]
    if len(streams) == 1:
        yield from streams[0]
    else:
        yield from heapq.merge(*streams, key=lambda r: (r[0], r[1]))


def iter_messages(
    bag_dir: str | os.PathLike, topics: str | Iterable[str] | None = None
) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, type_name, log_time_ns, cdr_bytes)`` in log-time order (ROS-free).

    A truncated file yields the messages of its complete chunks.
    """
    for log_time, _, schema, channel, message in _iter_records(bag_dir, topics):
        yield channel.topic, (schema.name if schema is not None else ''), log_time, message.data


def iter_decoded(
    bag_dir: str | os.PathLike, topics: str | Iterable[str] | None = None
) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, log_time_ns, message)`` decoded by mcap-ros2-support.

    The decoder uses the bag's own ``ros2msg`` schemas (no ROS install needed).
    """
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        raise BagError(
            'iter_decoded needs the mcap-ros2-support package; install it in this environment'
        ) from None
    factories: dict[int, Any] = {}
    decoders: dict[tuple[int, int], Any] = {}
    for log_time, file_index, schema, channel, message in _iter_records(bag_dir, topics):
        key = (file_index, channel.id)
        decoder = decoders.get(key)
        if decoder is None:
            factory = factories.setdefault(file_index, DecoderFactory())
            decoder = factory.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                enc = schema.encoding if schema is not None else '(no schema)'
                raise BagError(
                    f'cannot decode topic {channel.topic}: message encoding '
                    f'{channel.message_encoding!r}, '
                    f'schema encoding {enc!r}; only cdr with ros2msg schemas is supported'
                )
            decoders[key] = decoder
        yield channel.topic, log_time, decoder(message.data)

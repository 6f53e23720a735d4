"""Reading a bag's messages in log-time order, raw or decoded (ROS-free)."""

from __future__ import annotations

import contextlib
import heapq
import io
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema

from .errors import BagError
from .summary import ChunkScan, file_summary, resolve_bag


def _topic_filter(topics: str | Iterable[str] | None) -> set[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        return {topics}
    return set(topics)


def _file_records(
    path: Path, wanted: set[str] | None, ordered: bool = True
) -> Iterator[tuple[int, Schema | None, Channel, Message]]:
    """(log_time, schema, channel, message) of one file in log-time order (else file order)."""
    summary = file_summary(path)
    if summary is not None and summary.chunk_indexes:
        with open(path, 'rb') as f:
            # CRCs checked: a damaged chunk is refused, never decoded into wrong values
            reader = make_reader(f, validate_crcs=True)
            indexed = reader.iter_messages(
                topics=sorted(wanted) if wanted is not None else None, log_time_order=ordered
            )
            while True:
                try:
                    schema, channel, message = next(indexed)
                except StopIteration:
                    return
                except Exception as exc:  # noqa: BLE001 -- any fault of a damaged file
                    raise damaged_file_error(path, exc) from None
                yield message.log_time, schema, channel, message
    # No index (killed writer, or an unchunked file): scan, then sort (holds the file's
    # messages in memory).
    records = [
        (m.log_time, s, c, m)
        for s, c, m in ChunkScan(path).messages()
        if wanted is None or c.topic in wanted
    ]
    if ordered:
        records.sort(key=lambda r: r[0])
    yield from records


def damaged_file_error(path: Path, exc: BaseException) -> BagError:
    """Return the one-line error of an MCAP file whose index holds but whose data does not."""
    what = ' '.join(str(exc).split())[:160]
    return BagError(
        f'{path}: damaged MCAP data behind a valid index ({type(exc).__name__}'
        f'{": " + what if what else ""}); `vswt info` shows what the file still holds; '
        'record the run again or use an intact copy'
    )


def _iter_records(
    bag_dir: str | os.PathLike, topics: str | Iterable[str] | None, ordered: bool = True
) -> Iterator[tuple[int, int, Schema | None, Channel, Message]]:
    _, files, _ = resolve_bag(bag_dir)
    wanted = _topic_filter(topics)
    streams = [
        ((r[0], i, r[1], r[2], r[3]) for r in _file_records(path, wanted, ordered))
        for i, path in enumerate(files)
    ]
    if len(streams) == 1 or not ordered:
        for stream in streams:
            yield from stream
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
    bag_dir: str | os.PathLike, topics: str | Iterable[str] | None = None,
    ordered: bool = True,
) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, log_time_ns, message)`` decoded by mcap-ros2-support.

    The decoder uses the bag's own ``ros2msg`` schemas (no ROS install needed).
    ``ordered=False`` yields each file's messages in the order they are stored, file after
    file, which skips the log-time merge of the chunks (faster, for a reader that orders
    by itself).
    """
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        raise BagError(
            'iter_decoded needs the mcap-ros2-support package; install it in this environment'
        ) from None
    factories: dict[int, Any] = {}
    decoders: dict[tuple[int, int], Any] = {}
    for log_time, file_index, schema, channel, message in _iter_records(bag_dir, topics,
                                                                         ordered):
        key = (file_index, channel.id)
        decoder = decoders.get(key)
        if decoder is None:
            factory = factories.setdefault(file_index, DecoderFactory())
            try:   # the vendored msg parser prints its complaint: kept off the output
                with contextlib.redirect_stdout(io.StringIO()), \
                        contextlib.redirect_stderr(io.StringIO()):
                    decoder = factory.decoder_for(channel.message_encoding, schema)
            except Exception as exc:  # noqa: BLE001 -- a schema that does not parse
                name = schema.name if schema is not None else '(no schema)'
                raise BagError(
                    f'cannot decode topic {channel.topic}: its schema {name} is not a valid '
                    f'ros2msg definition ({type(exc).__name__}: '
                    f'{" ".join(str(exc).split())[:160]}); the bag is damaged: record it '
                    'again or exclude the topic'
                ) from None
            if decoder is None:
                enc = schema.encoding if schema is not None else '(no schema)'
                raise BagError(
                    f'cannot decode topic {channel.topic}: message encoding '
                    f'{channel.message_encoding!r}, '
                    f'schema encoding {enc!r}; only cdr with ros2msg schemas is supported'
                )
            decoders[key] = decoder
        try:
            value = decoder(message.data)
        except Exception as exc:  # noqa: BLE001 -- a payload that does not fit its schema
            raise BagError(
                f'cannot decode a message of {channel.topic} at log time {log_time} ns '
                f'({type(exc).__name__}: {" ".join(str(exc).split())[:160]}); the bag is '
                'damaged: record it again or exclude the topic'
            ) from None
        yield channel.topic, log_time, value



def topic_schemas(bag_dir: str | os.PathLike) -> dict[str, tuple[str, str]]:
    """Return topic -> (type name, ``ros2msg`` definition text) as the bag stores them.

    Read from the files' summaries, or by scanning a file that has none (a killed writer).
    """
    _, files, _ = resolve_bag(bag_dir)
    out: dict[str, tuple[str, str]] = {}
    for path in files:
        summary = file_summary(path)
        if summary is not None and summary.channels:
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is not None and channel.topic not in out:
                    out[channel.topic] = (schema.name, _schema_text(path, schema))
            continue
        for schema, channel, _m in ChunkScan(path).messages():
            if schema is not None and channel.topic not in out:
                out[channel.topic] = (schema.name, _schema_text(path, schema))
    return out


def _schema_text(path, schema: Schema) -> str:
    """Return the ``ros2msg`` text of a schema; a BagError if it is not UTF-8 (damaged)."""
    try:
        return schema.data.decode()
    except UnicodeDecodeError as exc:
        raise BagError(f'{path}: the schema of {schema.name} is not UTF-8 text (byte '
                       f'{exc.start}): a damaged file; record the run again') from None

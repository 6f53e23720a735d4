"""The one module that touches the private state of ``mcap.writer.Writer``.

:class:`vswt_bag.writer.BagWriter` keeps a bag readable when a write fails mid-chunk: it
remembers the writer's summary state after each complete chunk and, on a failure, puts the
writer back to it before it writes the summary. mcap 1.6 (requirements.txt) has no public
API for that, so these functions use its name-mangled attributes (``_Writer__...``),
listed in :data:`PRIVATE_ATTRIBUTES`. ``tests/unit/test_private_apis.py`` checks that the
pinned mcap still has each of them, and fails naming the missing one when it does not.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

#: The private attributes of ``mcap.writer.Writer`` used here (after construction).
PRIVATE_ATTRIBUTES = ('_Writer__statistics', '_Writer__chunk_indices',
                      '_Writer__metadata_indexes', '_Writer__attachment_indexes',
                      '_Writer__summary_offsets', '_Writer__data_section_crc',
                      '_Writer__schemas', '_Writer__channels', '_Writer__record_builder',
                      '_Writer__chunk_builder', '_Writer__repeat_schemas',
                      '_Writer__repeat_channels')


def writer_state(writer: Any) -> tuple | None:
    """Return the summary state of an mcap 1.6 Writer (None if this mcap version lacks it).

    ``writer`` is an ``mcap.writer.Writer``, typed Any: its private attributes are used.
    """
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


def restore_state(writer: Any, state: tuple) -> None:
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


def summary_without_repeats(writer: Any) -> None:
    """Make ``finish()`` write the index alone (schemas and channels stay in the chunks)."""
    writer._Writer__repeat_schemas = False
    writer._Writer__repeat_channels = False


def missing_attributes(writer: Any) -> list[str]:
    """Return the :data:`PRIVATE_ATTRIBUTES` that ``writer`` does not have."""
    return [name for name in PRIVATE_ATTRIBUTES if not hasattr(writer, name)]

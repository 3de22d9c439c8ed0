"""Message records into an open ``mcap`` writer's current chunk, a few microseconds each.

:meth:`mcap.writer.Writer.add_message` builds a ``Message`` record object and writes its six
fields through six method calls, ~12 us a message in CPython; a recorder of a 1 kHz suite
(~18 messages a millisecond) spends a fifth of a core on it, in a thread that holds the GIL
the control loop needs. :class:`MessageAppender` writes the same record with one
``struct.pack`` and keeps the same bookkeeping (the chunk's message index, packed in one call
too, its time range, the file's statistics), so the file is byte for byte the one
``add_message`` writes.

The bookkeeping lives in the writer's private attributes (``mcap`` 1.6, the version
``requirements.txt`` pins). When they are not there (another ``mcap``, or a writer without
chunks), :meth:`MessageAppender.add` is ``Writer.add_message`` itself.
"""

from __future__ import annotations

import struct
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

OPCODE_MESSAGE = int(Opcode.MESSAGE)

_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
"""opcode, record length, channel id, sequence, log time, publish time (MCAP ``Message``)."""

_FIELDS_LENGTH = 2 + 4 + 8 + 8
"""Bytes of a ``Message`` record's fields before its data."""


class PackedMessageIndex(MessageIndex):
    """A chunk's ``MessageIndex`` record of one channel, its ``(log time, offset)`` pairs packed
    with one ``struct.pack`` instead of two calls each (the same bytes)."""

    def write(self, stream: RecordBuilder) -> None:
        records = self.records
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(records) * 16)
        stream.write(struct.pack(f"<{2 * len(records)}Q", *(v for pair in records for v in pair)))
        stream.finish_record()


class MessageAppender:
    """``add(channel_id, log_time, publish_time, data)``: what ``writer.add_message`` does with
    ``sequence=0``, without its per-call objects (see the module docstring)."""

    def __init__(self, writer: Writer) -> None:
        self._writer = writer
        self._statistics: Any = getattr(writer, "_Writer__statistics", None)
        self._builder: Any = getattr(writer, "_Writer__chunk_builder", None)
        self._chunk_size: Any = getattr(writer, "_Writer__chunk_size", None)
        self._finalize: Any = getattr(writer, "_Writer__finalize_chunk", None)
        buffer = getattr(getattr(self._builder, "record_writer", None), "_buffer", None)
        self.fast = None not in (self._statistics, self._builder, self._chunk_size, self._finalize, buffer)
        if not self.fast:
            self.add = self._add_message  # type: ignore[method-assign]

    def _add_message(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        self._writer.add_message(
            channel_id=channel_id, log_time=log_time, data=data, publish_time=publish_time
        )

    def add(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        """Append one ``Message`` record (sequence 0) to the current chunk; finish the chunk
        when it has grown past the writer's chunk size, as ``add_message`` does."""
        stats, builder = self._statistics, self._builder
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1

        if builder.num_messages == 0 or log_time < builder.message_start_time:
            builder.message_start_time = log_time
        if log_time > builder.message_end_time:
            builder.message_end_time = log_time
        buffer = builder.record_writer._buffer  # replaced by each finished chunk
        index = builder.message_indices.get(channel_id)
        if index is None:
            index = builder.message_indices[channel_id] = PackedMessageIndex(channel_id, [])
        index.records.append((log_time, buffer.tell()))
        builder.num_messages += 1
        buffer.write(
            _MESSAGE_HEADER.pack(
                OPCODE_MESSAGE, _FIELDS_LENGTH + len(data), channel_id, 0, log_time, publish_time
            )
        )
        buffer.write(data)
        if buffer.tell() > self._chunk_size:
            self._finalize()

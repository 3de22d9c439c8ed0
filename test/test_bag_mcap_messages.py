"""MessageAppender writes the bytes mcap's own Writer.add_message writes."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pandahrc.bags.mcap_messages import MessageAppender

Message = tuple[int, int, int, bytes]


def _messages(seed: int, n: int, channels: int) -> list[Message]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        size = int(rng.choice([0, 1, 7, 8, 9, 356, 4000]))
        log = int(rng.integers(0, 2**62))  # out of order on purpose
        out.append((int(rng.integers(1, channels + 1)), log, int(rng.integers(0, 2**63)), rng.bytes(size)))
    return out


def _file(messages: list[Message], fast: bool, chunk_size: int, chunking: bool = True) -> bytes:
    stream = io.BytesIO()
    writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD, use_chunking=chunking)
    writer.start(profile="ros2", library="test")
    schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
    for c in range(3):
        writer.register_channel(f"/t{c}", "cdr", schema)
    appender = MessageAppender(writer)
    for channel_id, log, pub, data in messages:
        if fast:
            appender.add(channel_id, log, pub, data)
        else:
            writer.add_message(channel_id=channel_id, log_time=log, data=data, publish_time=pub)
    writer.finish()
    return stream.getvalue()


@pytest.mark.parametrize("chunk_size", [1, 300, 4096, 1 << 20])
@pytest.mark.parametrize("seed", [0, 1])
def test_same_bytes_as_add_message(chunk_size: int, seed: int) -> None:
    messages = _messages(seed, 400, 3)
    assert _file(messages, fast=True, chunk_size=chunk_size) == _file(
        messages, fast=False, chunk_size=chunk_size
    )


def test_the_file_reads_back() -> None:
    messages = _messages(2, 50, 3)
    data = _file(messages, fast=True, chunk_size=1000)
    read = [
        (m.channel_id, m.log_time, m.publish_time, m.data)
        for _, _, m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=False)
    ]
    assert read == messages
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 50
    assert summary.statistics.message_start_time == min(m[1] for m in messages)
    assert summary.statistics.message_end_time == max(m[1] for m in messages)


def test_no_messages_is_the_empty_file() -> None:
    assert _file([], fast=True, chunk_size=100) == _file([], fast=False, chunk_size=100)


def test_a_writer_without_chunks_uses_add_message() -> None:
    messages = _messages(3, 30, 3)
    writer = Writer(io.BytesIO(), use_chunking=False)
    assert not MessageAppender(writer).fast
    assert _file(messages, fast=True, chunk_size=100, chunking=False) == _file(
        messages, fast=False, chunk_size=100, chunking=False
    )

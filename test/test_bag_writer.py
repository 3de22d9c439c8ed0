"""BagWriter without its thread: ``pump`` in the caller's thread writes what the thread would."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pandahrc.bags.errors import BagError
from pandahrc.bags.writer import BagWriter

Message = tuple[int, int, bytes]


def _messages(n: int) -> list[Message]:
    rng = np.random.default_rng(0)
    return [
        (1_000_000_000 + i * 1_000_000, 2_000 + i, rng.bytes(int(rng.integers(0, 900)))) for i in range(n)
    ]


def _write(path: Path, messages: list[Message], threaded: bool, pump_every: int = 0) -> BagWriter:
    # no periodic flush: the chunks then end by size alone, the same in both modes
    writer = BagWriter(path, chunk_size=4096, flush_period=1e9, threaded=threaded)
    cid = writer.add_topic("/a", "std_msgs/msg/String")
    for i, (log, pub, data) in enumerate(messages, 1):
        assert writer.put(cid, log, pub, data)
        if pump_every and i % pump_every == 0:
            writer.pump()
    writer.close()
    return writer


def _read(mcap: Path) -> list[Message]:
    with mcap.open("rb") as f:
        return [(m.log_time, m.publish_time, m.data) for _, _, m in make_reader(f).iter_messages()]


def _writer_threads() -> int:
    return sum(t.name == "bag-writer" for t in threading.enumerate())


def test_pumped_in_the_callers_thread_the_file_is_the_threaded_writers_byte_for_byte(tmp_path: Path) -> None:
    messages = _messages(500)
    before = _writer_threads()
    writer = BagWriter(tmp_path / "inline", threaded=False)
    assert _writer_threads() == before  # no thread started
    writer.close()
    (tmp_path / "pumped").mkdir()
    (tmp_path / "threaded").mkdir()  # the same bag name: the metadata holds the file's name
    _write(tmp_path / "pumped" / "bag", messages, threaded=False, pump_every=37)
    _write(tmp_path / "threaded" / "bag", messages, threaded=True)
    pumped = (tmp_path / "pumped" / "bag" / "bag_0.mcap").read_bytes()
    assert pumped == (tmp_path / "threaded" / "bag" / "bag_0.mcap").read_bytes()
    assert len(pumped) > 3 * 4096  # several chunks
    assert _read(tmp_path / "pumped" / "bag" / "bag_0.mcap") == messages


def test_close_writes_what_was_never_pumped(tmp_path: Path) -> None:
    messages = _messages(120)
    writer = _write(tmp_path / "bag", messages, threaded=False)
    assert _read(tmp_path / "bag" / "bag_0.mcap") == messages
    assert writer.close().counts == {"/a": 120}  # idempotent


def test_pump_returns_what_it_wrote_and_a_threaded_writer_refuses_it(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "inline", threaded=False)
    cid = writer.add_topic("/a", "std_msgs/msg/String")
    for log, pub, data in _messages(7):
        writer.put(cid, log, pub, data)
    assert writer.pump() == 7
    assert writer.pump() == 0
    writer.close()
    threaded = BagWriter(tmp_path / "threaded")
    with pytest.raises(RuntimeError, match="own thread"):
        threaded.pump()
    threaded.close()


def test_a_failed_write_is_kept_for_close_and_later_messages_are_refused(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "bag", threaded=False)
    cid = writer.add_topic("/a", "std_msgs/msg/String")
    writer.put(cid + 99, 1, 1, b"no such channel")
    assert writer.pump() == 0
    assert not writer.put(cid, 2, 2, b"after the failure")
    with pytest.raises(BagError, match="failed"):
        writer.close()

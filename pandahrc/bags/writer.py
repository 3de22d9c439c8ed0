"""BagWriter: raw CDR messages into a rosbag2-compatible MCAP file, never blocking the caller.

Output layout (like ``ros2 bag record -o``):

* ``PATH`` not ending in ``.mcap``: a bag *directory* ``PATH/`` holding ``PATH_0.mcap`` plus, on
  close, ``metadata.yaml`` (rosbag2 BagMetadata version 9). The directory must not exist or be
  empty.
* ``PATH.mcap``: that single file, no ``metadata.yaml`` (``ros2 bag play`` accepts both).

The file: profile ``ros2``, one ``ros2msg`` schema per type (full text from
:mod:`pandahrc.bags.schema`), one ``cdr`` channel per topic with ``offered_qos_profiles`` and
``topic_type_hash`` metadata, zstd-compressed chunks, a summary and the ``rosbag2`` Metadata
record on close.

Messages are written by :class:`~pandahrc.bags.mcap_messages.MessageAppender` (the bytes of
``mcap``'s ``add_message``, for a fraction of its cost).

Threading: :meth:`BagWriter.put` only appends ``(channel, log_time, publish_time, bytes)`` to a
bounded deque (no lock on the normal path); a writer thread drains it into the MCAP writer and
flushes a chunk at least every ``flush_period`` seconds, so a killed process loses at most that
much. When the queue is full the message is dropped and counted; :meth:`BagWriter.close`
returns the counts and the drops.

``threaded=False`` starts no thread: the owner calls :meth:`BagWriter.pump` (what the thread does
in one turn) from its own thread. That is for a process whose one thread does everything in turn,
as a lockstep chain does: nothing is published while it writes, and there is no second thread to
hand the GIL to and back (on two cores the handovers, not the writing, cost the chain most of
what recording costs it). A thread that must keep a deadline keeps the writer thread: a chunk's
compression takes milliseconds.
"""

from __future__ import annotations

import atexit
import collections
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from pandahrc import __version__
from pandahrc.bags.errors import BagError
from pandahrc.bags.mcap_messages import MessageAppender
from pandahrc.bags.metadata import (
    MCAP_METADATA_KEY,
    MCAP_METADATA_NAME,
    FileEntry,
    TopicEntry,
    bag_metadata,
    serialized_metadata,
    write_metadata_yaml,
)
from pandahrc.bags.schema import message_definition
from pandahrc.bags.types import normalize_type

LIBRARY = f"pandahrc {__version__} (mcap python)"

#: ``(log_time_ns, cdr bytes) -> [(channel_id, cdr bytes), ...]``: messages computed from another topic's
Derivation = Callable[[int, bytes], list[tuple[int, bytes]]]


@dataclass
class WriteStats:
    """What a closed :class:`BagWriter` wrote."""

    path: str  # the bag directory, or the .mcap file when recording to a file
    mcap_path: str
    counts: dict[str, int] = field(default_factory=dict)  # messages written per topic
    drops: dict[str, int] = field(default_factory=dict)  # messages dropped (queue full) per topic
    start_ns: int = 0
    end_ns: int = 0

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    @property
    def dropped(self) -> int:
        return sum(self.drops.values())

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9


def resolve_output(path: str | Path) -> tuple[Path | None, Path]:
    """``(bag directory or None, mcap file)`` for an output path; :class:`BagError` if it is taken."""
    path = Path(path)
    if path.suffix == ".mcap":
        if path.exists():
            raise BagError(f"output file {path} exists already, not overwriting")
        if not path.parent.is_dir():
            raise BagError(f"output directory {path.parent} does not exist")
        return None, path
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise BagError(f"output {path} exists already and is not an empty directory, not overwriting")
    return path, path / f"{path.name}_0.mcap"


@dataclass
class _Topic:
    name: str
    type: str
    qos_yaml: str
    type_hash: str
    channel_id: int
    count: int = 0
    start_ns: int = 0
    end_ns: int = 0


class BagWriter:
    """Thread-safe, non-blocking recorder back end (see the module docstring)."""

    def __init__(
        self,
        path: str | Path,
        *,
        queue_size: int = 200_000,
        chunk_size: int = 1 << 20,
        flush_period: float = 1.0,
        threaded: bool = True,
    ) -> None:
        self._directory, self._mcap_path = resolve_output(path)
        self._path = Path(path)
        if self._directory is not None:
            self._directory.mkdir(parents=True, exist_ok=True)
        self._stream: IO[bytes] = open(self._mcap_path, "wb")  # noqa: SIM115 - closed in close()
        try:
            self._mcap = McapWriter(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
            self._mcap.start(profile=Profile.ROS2, library=LIBRARY)
            self._mcap.flush()
            self._append = MessageAppender(self._mcap).add
        except BaseException:
            self._stream.close()
            raise
        self._lock = threading.Lock()  # guards the mcap writer and the topic tables
        self._queue: collections.deque[tuple[int, int, int, bytes]] = collections.deque()
        self._max_queue = int(queue_size)
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._drops: dict[int, int] = collections.defaultdict(int)
        self._derived: dict[int, Derivation] = {}
        self._drop_lock = threading.Lock()
        self._flush_period = float(flush_period)
        self._stop = threading.Event()
        self._closed = False
        self._error: BaseException | None = None
        self._stats: WriteStats | None = None
        self._last_flush = time.monotonic()
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
            self._thread.start()
        atexit.register(self.close)

    # -- producer side ---------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The bag directory, or the ``.mcap`` file when writing a single file."""
        return self._directory if self._directory is not None else self._mcap_path

    @property
    def mcap_path(self) -> Path:
        return self._mcap_path

    def add_topic(self, topic: str, type_name: str, offered_qos_yaml: str = "", type_hash: str = "") -> int:
        """Register a topic (idempotent); returns the channel id to :meth:`put` with."""
        type_name = normalize_type(type_name)
        with self._lock:
            existing = self._topics.get(topic)
            if existing is not None:
                if existing.type != type_name:
                    raise BagError(f"topic {topic} already recorded as {existing.type}, not {type_name}")
                return existing.channel_id
            if self._closed:
                raise BagError(f"bag {self.path} is closed")
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                text = message_definition(type_name)
                schema_id = self._mcap.register_schema(type_name, SchemaEncoding.ROS2, text.encode())
                self._schemas[type_name] = schema_id
            metadata = {"offered_qos_profiles": offered_qos_yaml, "topic_type_hash": type_hash}
            channel_id = self._mcap.register_channel(topic, MessageEncoding.CDR, schema_id, metadata)
            entry = _Topic(topic, type_name, offered_qos_yaml, type_hash, channel_id)
            self._topics[topic] = entry
            self._by_channel[channel_id] = entry
            return channel_id

    def derive(self, source_channel_id: int, derivation: Derivation) -> None:
        """Also write what ``derivation(log_ns, data)`` returns (``[(channel_id, bytes)]``, logged
        at the same time) for every message of one channel; it runs in the writer thread, so the
        recording callback stays a queue append."""
        with self._lock:
            self._derived[source_channel_id] = derivation

    def update_topic_qos(self, topic: str, offered_qos_yaml: str) -> None:
        """New offered profiles for ``metadata.yaml`` (the MCAP channel record keeps the first)."""
        with self._lock:
            if topic in self._topics:
                self._topics[topic].qos_yaml = offered_qos_yaml

    def put(self, channel_id: int, log_time_ns: int, publish_time_ns: int, data: bytes) -> bool:
        """Queue one message; never blocks. ``False`` (and a counted drop) if the queue is full."""
        if self._closed:
            return False
        if len(self._queue) >= self._max_queue:
            with self._drop_lock:
                self._drops[channel_id] += 1
            return False
        self._queue.append((channel_id, log_time_ns, publish_time_ns, data))
        return True

    @property
    def queued(self) -> int:
        return len(self._queue)

    # -- writer thread -----------------------------------------------------------------------
    def _drain(self) -> int:
        queue = self._queue
        n = 0
        with self._lock:
            derived = self._derived
            while queue:
                channel_id, log_ns, pub_ns, data = queue.popleft()
                self._add(channel_id, log_ns, pub_ns, data)
                derivation = derived.get(channel_id)
                if derivation is not None:
                    for out_channel, out_data in derivation(log_ns, data):
                        self._add(out_channel, log_ns, pub_ns, out_data)
                n += 1
                if n >= 5000:  # let add_topic in now and then
                    break
        return n

    def _add(self, channel_id: int, log_ns: int, pub_ns: int, data: bytes) -> None:
        self._append(channel_id, log_ns, pub_ns, data)
        topic = self._by_channel[channel_id]
        if topic.count == 0 or log_ns < topic.start_ns:
            topic.start_ns = log_ns
        if log_ns > topic.end_ns:
            topic.end_ns = log_ns
        topic.count += 1

    def _turn(self) -> int:
        """Write what is queued (up to 5000 messages) and flush a chunk if ``flush_period`` has
        passed since the last; the number written."""
        n = self._drain()
        now = time.monotonic()
        if now - self._last_flush >= self._flush_period:
            with self._lock:
                self._mcap.flush()
            self._last_flush = now
        return n

    def pump(self) -> int:
        """Write everything queued now, in the caller's thread (``threaded=False``); the number
        written. A failure is kept for :meth:`close` to raise, and later messages are dropped."""
        if self._thread is not None:
            raise RuntimeError("BagWriter.pump: this writer has its own thread (threaded=True)")
        if self._error is not None:
            return 0
        written = 0
        try:
            while n := self._turn():
                written += n
        except BaseException as exc:  # noqa: BLE001 - reported by close()
            self._error = exc
            self._closed = True
        return written

    def _run(self) -> None:
        try:
            while True:
                stopping = self._stop.is_set()
                if self._turn() == 0:
                    if stopping:
                        break
                    time.sleep(0.002)
        except BaseException as exc:  # noqa: BLE001 - reported by close()
            self._error = exc
            self._closed = True

    # -- closing -------------------------------------------------------------------------------
    def close(self) -> WriteStats:
        """Drain the queue, write the summary, metadata record and ``metadata.yaml``; idempotent."""
        if self._stats is not None:
            return self._stats
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        else:
            self.pump()
        atexit.unregister(self.close)
        stats = self._collect_stats()
        try:
            if self._error is None:
                with self._lock:
                    text = serialized_metadata(self._metadata(stats))
                    self._mcap.add_metadata(MCAP_METADATA_NAME, {MCAP_METADATA_KEY: text})
                    self._mcap.finish()
        finally:
            self._stream.close()
            self._stats = stats
        if self._error is not None:
            raise BagError(f"writing {self._mcap_path} failed: {self._error}")
        if self._directory is not None:
            write_metadata_yaml(self._directory, self._metadata(stats))
        return stats

    def _collect_stats(self) -> WriteStats:
        stats = WriteStats(path=str(self.path), mcap_path=str(self._mcap_path))
        with self._lock:
            topics = list(self._topics.values())
        for t in topics:
            stats.counts[t.name] = t.count
        with self._drop_lock:
            for channel_id, n in self._drops.items():
                stats.drops[self._by_channel[channel_id].name] = n
        counted = [t for t in topics if t.count]
        stats.start_ns = min((t.start_ns for t in counted), default=0)
        stats.end_ns = max((t.end_ns for t in counted), default=0)
        return stats

    def _metadata(self, stats: WriteStats) -> dict[str, Any]:
        topics = [TopicEntry(t.name, t.type, t.qos_yaml, t.type_hash, t.count) for t in self._topics.values()]
        files = [
            FileEntry(
                self._mcap_path.name,
                stats.start_ns,
                max(0, stats.end_ns - stats.start_ns),
                stats.message_count,
            )
        ]
        return bag_metadata(topics, files)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""Reading bags: a bag directory (``metadata.yaml`` + ``*.mcap``) or a single ``.mcap`` file.

A finished file is read through its summary section (channels, schemas, statistics), which
costs a few reads at the end of the file. A file without one (the recorder was killed, the disk
filled up) is *recovered*: its records are read in order until the first damaged one, and
everything before it is usable; :attr:`BagReader.damage` then says what happened and where.

Errors are :class:`~pandahrc.bags.errors.BagError` with a one-line message: missing path,
not an MCAP file, unknown message type, a topic filter that matches nothing.

Example::

    with BagReader("run1") as bag:
        for msg in bag.messages(["/joint_states"]):
            print(msg.log_time, len(msg.data))
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, MessageIndex, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from pandahrc.bags.errors import BagError
from pandahrc.bags.metadata import read_metadata_yaml
from pandahrc.bags.types import message_class

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str  # as stored (schema name), normally 'pkg/msg/Type'
    count: int
    offered_qos_profiles: str  # channel metadata YAML, '' if absent
    type_hash: str


@dataclass(frozen=True)
class RawMessage:
    """One stored message: the CDR bytes as recorded plus both time stamps [ns]."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class FileIndex:
    """What is known about one ``.mcap`` file of a bag."""

    path: Path
    size: int
    has_summary: bool
    channels: dict[int, Channel] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)  # per channel id
    start_ns: int = 0
    end_ns: int = 0
    damage: str | None = None  # why and where reading stopped early

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def _is_mcap(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def bag_files(path: str | Path) -> list[Path]:
    """The ``.mcap`` files of a bag path (directory or file), in recording order."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"no such bag: {path}")
    if path.is_dir():
        meta = read_metadata_yaml(path)
        files: list[Path] = []
        if meta is not None:
            files = [path / Path(p).name for p in meta.get("relative_file_paths") or []]
            files = [f for f in files if f.is_file()]
        if not files:
            files = sorted(p for p in path.glob("*.mcap") if p.is_file())
        if not files:
            raise BagError(f"no .mcap file in bag directory {path}")
    else:
        files = [path]
    for f in files:
        if not _is_mcap(f):
            raise BagError(f"not an MCAP file: {f}")
    return files


def _has_footer_magic(path: Path, size: int) -> bool:
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(-len(MAGIC), os.SEEK_END)
        return f.read(len(MAGIC)) == MAGIC


def _index_from_summary(path: Path, size: int) -> FileIndex | None:
    if not _has_footer_magic(path, size):
        return None
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - any damage in the summary means: recover by scanning
        return None
    if summary is None or summary.statistics is None:
        return None
    stats = summary.statistics
    index = FileIndex(
        path=path,
        size=size,
        has_summary=True,
        channels=dict(summary.channels),
        schemas=dict(summary.schemas),
        counts=dict(stats.channel_message_counts),
    )
    if stats.message_count:
        index.start_ns, index.end_ns = stats.message_start_time, stats.message_end_time
    return index


def _records(path: Path, size: int) -> Iterator[tuple[Any, int]]:
    """Top-level records with the offset after each; stops at the footer."""
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=max(size, 1))
        stream = reader._stream  # noqa: SLF001 - the byte count gives the damage offset
        for record in reader.records:
            yield record, stream.count
            if isinstance(record, (DataEnd, Footer)):
                return


def _damage(path: Path, exc: BaseException | None, offset: int, size: int) -> str:
    if exc is None:
        return f"{path.name}: ends at byte {offset} of {size} without a summary section"
    truncated = isinstance(exc, (EndOfFile, RecordLengthLimitExceeded, struct.error))
    reason = "truncated" if truncated else f"damaged ({exc})"
    return f"{path.name}: {reason} at byte {offset} of {size}, no summary section"


def _chunk_messages(chunk: Chunk, index: FileIndex) -> list[Message]:
    """Decompress a chunk: register its schemas/channels, return its messages by log time."""
    messages = []
    for r in breakup_chunk(chunk, validate_crc=True):
        if isinstance(r, Schema):
            index.schemas[r.id] = r
        elif isinstance(r, Channel):
            index.channels[r.id] = r
        elif isinstance(r, Message):
            messages.append(r)
    messages.sort(key=lambda m: m.log_time)
    return messages


def _scan(path: Path, size: int, index: FileIndex) -> Iterator[list[Message]]:
    """Read records in order until the end or the first damage, yielding each chunk's messages
    (sorted by log time; loose messages one by one). ``index`` gets channels/schemas/damage."""
    offset = len(MAGIC)
    ended = False
    try:
        for record, offset in _records(path, size):  # noqa: B007 - offset is read after the loop
            if isinstance(record, Chunk):
                yield _chunk_messages(record, index)
            elif isinstance(record, Schema):
                index.schemas[record.id] = record
            elif isinstance(record, Channel):
                index.channels[record.id] = record
            elif isinstance(record, Message):
                yield [record]
            elif isinstance(record, (DataEnd, Footer)):
                ended = True
    except Exception as exc:  # noqa: BLE001 - whatever the damage, keep what was read before it
        index.damage = _damage(path, exc, offset, size)
    else:
        if not ended:
            index.damage = _damage(path, None, offset, size)


class _Counter:
    """Counts and time range of a scan, from MessageIndex records where possible."""

    def __init__(self, index: FileIndex) -> None:
        self.index = index
        self.start: int | None = None
        self.end: int | None = None

    def span(self, start: int, end: int) -> None:
        self.start = start if self.start is None else min(self.start, start)
        self.end = end if self.end is None else max(self.end, end)

    def messages(self, messages: list[Message]) -> None:
        counts = self.index.counts
        for m in messages:
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
        if messages:
            self.span(min(m.log_time for m in messages), max(m.log_time for m in messages))

    def chunk(self, chunk: Chunk, per_channel: dict[int, int], complete: bool) -> None:
        """A chunk and its message indexes: count from the indexes when they cover known channels,
        else decompress it (a chunk that registers a channel, or whose indexes were cut off)."""
        if complete and per_channel and all(cid in self.index.channels for cid in per_channel):
            for cid, n in per_channel.items():
                self.index.counts[cid] = self.index.counts.get(cid, 0) + n
            if any(per_channel.values()):
                self.span(chunk.message_start_time, chunk.message_end_time)
        else:
            self.messages(_chunk_messages(chunk, self.index))


def _scan_index(path: Path, size: int, index: FileIndex) -> None:
    """Fill ``index`` for a file without a usable summary, decompressing as few chunks as possible."""
    counter = _Counter(index)
    pending: Chunk | None = None
    per_channel: dict[int, int] = {}
    offset = len(MAGIC)
    ended = False
    try:
        for record, offset in _records(path, size):  # noqa: B007 - offset is read after the loop
            if isinstance(record, MessageIndex) and pending is not None:
                per_channel[record.channel_id] = len(record.records)
                continue
            if pending is not None:
                counter.chunk(pending, per_channel, complete=True)
                pending = None
            if isinstance(record, Chunk):
                pending, per_channel = record, {}
            elif isinstance(record, Schema):
                index.schemas[record.id] = record
            elif isinstance(record, Channel):
                index.channels[record.id] = record
            elif isinstance(record, Message):
                counter.messages([record])
            elif isinstance(record, (DataEnd, Footer)):
                ended = True
    except Exception as exc:  # noqa: BLE001 - whatever the damage, keep what was read before it
        index.damage = _damage(path, exc, offset, size)
    else:
        if not ended:
            index.damage = _damage(path, None, offset, size)
    if pending is not None:  # its message indexes may be incomplete: decompress it
        counter.chunk(pending, per_channel, complete=False)
    index.start_ns, index.end_ns = counter.start or 0, counter.end or 0


def index_file(path: Path) -> FileIndex:
    """Summary-based index of a file; a scan only when the summary is missing/damaged."""
    size = path.stat().st_size
    index = _index_from_summary(path, size)
    if index is not None:
        return index
    index = FileIndex(path=path, size=size, has_summary=False)
    _scan_index(path, size, index)
    if index.damage is None:
        index.damage = f"{path.name}: no summary section (recovered by a full scan)"
    return index


class BagReader:
    """A bag opened for reading; iterate :meth:`messages` (raw) or :meth:`decoded`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files = [index_file(f) for f in bag_files(self.path)]
        topics: dict[str, TopicInfo] = {}
        for f in self.files:
            for cid, ch in f.channels.items():
                schema = f.schemas.get(ch.schema_id)
                type_name = schema.name if schema is not None else ch.metadata.get("type", "")
                old = topics.get(ch.topic)
                count = f.counts.get(cid, 0) + (old.count if old else 0)
                topics[ch.topic] = TopicInfo(
                    name=ch.topic,
                    type=type_name,
                    count=count,
                    offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
                    type_hash=ch.metadata.get("topic_type_hash", ""),
                )
        self.topics: dict[str, TopicInfo] = dict(sorted(topics.items()))

    # -- summary ---------------------------------------------------------------------------
    @property
    def damage(self) -> str | None:
        """``None`` for intact files, else one line per damaged file joined by ``'; '`` (a damaged
        chunk behind an intact summary is found while reading: ask again after iterating)."""
        notes = [f.damage for f in self.files if f.damage]
        return "; ".join(notes) if notes else None

    @property
    def has_summary(self) -> bool:
        return all(f.has_summary for f in self.files)

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def start_ns(self) -> int:
        return min((f.start_ns for f in self.files if f.message_count), default=0)

    @property
    def end_ns(self) -> int:
        return max((f.end_ns for f in self.files if f.message_count), default=0)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    @property
    def size(self) -> int:
        return sum(f.size for f in self.files)

    def select_topics(self, topics: Iterable[str] | None) -> list[str]:
        """The bag topics named in ``topics`` (all if ``None``); :class:`BagError` if none match."""
        if topics is None:
            return list(self.topics)
        wanted = [t if t.startswith("/") else "/" + t for t in topics]
        chosen = [t for t in wanted if t in self.topics]
        if not chosen:
            raise BagError(
                f"no topic of {self.path} matches {' '.join(wanted) or '(empty filter)'} "
                f"(the bag has {', '.join(self.topics) or 'no topics'})"
            )
        return chosen

    def message_classes(self, topics: Sequence[str]) -> dict[str, Any]:
        """topic -> generated message class; :class:`BagError` for a type that is not installed."""
        out = {}
        for t in topics:
            try:
                out[t] = message_class(self.topics[t].type)
            except BagError as exc:
                raise BagError(f"topic {t}: {exc}") from None
        return out

    # -- iteration -------------------------------------------------------------------------
    def messages(
        self, topics: Iterable[str] | None = None, start_ns: int | None = None
    ) -> Iterator[RawMessage]:
        """Raw messages in log-time order (per file), optionally from ``start_ns`` on."""
        selected = set(self.select_topics(topics)) if topics is not None else None
        for f in self.files:
            yield from self._file_messages(f, selected, start_ns)

    def _file_messages(
        self, f: FileIndex, selected: set[str] | None, start_ns: int | None
    ) -> Iterator[RawMessage]:
        channels = {cid: ch for cid, ch in f.channels.items() if selected is None or ch.topic in selected}
        if not channels:
            return
        types = {
            cid: (f.schemas[ch.schema_id].name if ch.schema_id in f.schemas else "")
            for cid, ch in channels.items()
        }
        if f.has_summary:
            with open(f.path, "rb") as stream:
                reader = make_reader(stream)
                topic_names = sorted({ch.topic for ch in channels.values()})
                found = reader.iter_messages(topics=topic_names, starting_at=start_ns, log_time_order=True)
                try:
                    for _, ch, m in found:
                        yield RawMessage(
                            ch.topic, types.get(ch.id, ""), m.log_time, m.publish_time, bytes(m.data)
                        )
                except Exception as exc:  # noqa: BLE001 - a chunk the summary points to is damaged
                    # (bit rot, a bogus size in its header): keep what was read before it
                    reason = " ".join(str(exc).split())[:200] or "unreadable"
                    f.damage = (
                        f"{f.path.name}: chunk damaged ({type(exc).__name__}: {reason}), "
                        "messages after it not read"
                    )
            return
        yield from self._recovered_messages(f, channels, types, start_ns)

    def _recovered_messages(
        self, f: FileIndex, channels: dict[int, Channel], types: dict[int, str], start_ns: int | None
    ) -> Iterator[RawMessage]:
        for batch in _scan(f.path, f.size, FileIndex(path=f.path, size=f.size, has_summary=False)):
            for m in batch:
                if m.channel_id in channels and (start_ns is None or m.log_time >= start_ns):
                    ch = channels[m.channel_id]
                    yield RawMessage(ch.topic, types[m.channel_id], m.log_time, m.publish_time, bytes(m.data))

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[RawMessage, Any]]:
        """``(raw, message object)`` pairs, deserialized with rclpy."""
        from rclpy.serialization import deserialize_message

        selected = self.select_topics(topics)
        classes = self.message_classes(selected)
        for raw in self.messages(selected):
            yield raw, deserialize_message(raw.data, classes[raw.topic])

    def close(self) -> None:
        """Nothing stays open between iterations; kept for the context-manager protocol."""

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

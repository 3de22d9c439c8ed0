"""Damaged MCAP files for the bad-input corpus: truncations at every record (chunk) boundary,
bit rot inside compressed chunks, huge sizes in record and chunk headers, random bytes.

Layout (MCAP spec): 8 magic bytes, then records of ``opcode u8 | length u64 | content``; a Chunk
(opcode 0x06) holds ``start u64 | end u64 | uncompressed_size u64 | crc u32 | compression
(u32 length + text) | records (u64 length + bytes)``.
"""

from __future__ import annotations

import random
import struct
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
CHUNK = 0x06


def small_bag(path: Path, n: int = 300, chunk_size: int = 1500) -> Path:
    """A finished single-file bag of ``n`` String messages in several small zstd chunks."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from pandahrc.bags.writer import BagWriter

    writer = BagWriter(path, chunk_size=chunk_size)
    cid = writer.add_topic("/corpus/text", "std_msgs/msg/String")
    for i in range(n):
        t = 1_000_000_000 + i * 1_000_000
        writer.put(cid, t, t, serialize_message(String(data=f"message {i} " + "x" * (i % 37))))
    writer.close()
    return next(path.glob("*.mcap"))


def records(data: bytes) -> list[tuple[int, int, int]]:
    """``(opcode, offset, total length)`` of every record after the leading magic."""
    out, at = [], len(MAGIC)
    while at + 9 <= len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, at)
        out.append((opcode, at, 9 + length))
        at += 9 + length
    return out


def variants(data: bytes, seed: int = 7) -> dict[str, bytes]:
    """Name -> bytes of a damaged copy of the MCAP file ``data``."""
    out: dict[str, bytes] = {}
    recs = records(data)
    chunks = [r for r in recs if r[0] == CHUNK]
    assert len(chunks) >= 3, "the corpus needs a bag of several chunks"
    for i, (_op, at, length) in enumerate(chunks):
        out[f"truncated_at_chunk_{i}_start"] = data[:at]
        out[f"truncated_in_chunk_{i}_header"] = data[: at + 20]
        out[f"truncated_in_chunk_{i}_data"] = data[: at + length // 2]
        out[f"truncated_at_chunk_{i}_end"] = data[: at + length]
    rng = random.Random(seed)
    for i, (_op, at, length) in enumerate(chunks[:3]):
        compression_len = struct.unpack_from("<I", data, at + 9 + 28)[0]
        body = at + 9 + 32 + compression_len + 8  # the compressed bytes
        rotted = bytearray(data)
        for k in range(8):
            rotted[body + 4 + (k * 7) % max(1, at + length - body - 4)] ^= 1 << rng.randrange(8)
        out[f"bit_rot_in_chunk_{i}"] = bytes(rotted)
        zeroed = bytearray(data)
        zeroed[body : at + length] = bytes(at + length - body)
        out[f"zeroed_chunk_{i}"] = bytes(zeroed)
    at = chunks[1][1]
    for name, offset, fmt, value in (
        ("huge_chunk_record_length", at + 1, "<Q", 2**62),
        ("huge_uncompressed_size", at + 9 + 16, "<Q", 2**62),
        ("uncompressed_size_too_small", at + 9 + 16, "<Q", 3),
        ("huge_compression_name_length", at + 9 + 28, "<I", 2**31),
        ("huge_chunk_records_length", at + 9 + 32 + 4 + 4, "<Q", 2**62),
        ("huge_first_record_length", len(MAGIC) + 1, "<Q", 2**62),
    ):
        bogus = bytearray(data)
        struct.pack_into(fmt, bogus, offset, value)
        out[name] = bytes(bogus)
        # the same without the summary section: the reader must walk the records to find it
        out[f"{name}_no_summary"] = bytes(bogus[: chunks[-1][1] + chunks[-1][2]])
    footer_at = len(data) - len(MAGIC) - 9 - 20  # Footer: opcode, length, summary_start, offset, crc
    bogus = bytearray(data)
    struct.pack_into("<Q", bogus, footer_at + 9, 2**62)
    out["huge_summary_start"] = bytes(bogus)
    bogus = bytearray(data)
    struct.pack_into("<Q", bogus, footer_at + 9, len(MAGIC) + 3)
    out["summary_start_inside_a_record"] = bytes(bogus)
    out["random_bytes"] = rng.randbytes(4096)
    out["magic_then_random_bytes"] = MAGIC + rng.randbytes(4096)
    out["magic_only"] = MAGIC
    out["empty"] = b""
    out["header_only"] = data[: recs[0][1] + recs[0][2]]
    out["half_magic"] = MAGIC[:4]
    return out

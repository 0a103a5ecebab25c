"""Decompressing a log's chunks without trusting them (issue 15: a decompression bomb).

``mcap``'s own :func:`~mcap.stream_reader.breakup_chunk` hands a chunk's declared
``uncompressed_size`` to ``zstandard.decompress`` (which allocates it up front: a 40-byte
chunk can ask for 8 GiB) and lets ``lz4`` inflate without a bound. Here a chunk may declare
at most :data:`MAX_CHUNK_BYTES` (and at most :data:`MAX_RATIO` times its compressed size
beyond 1 MiB, so that inflating and parsing cost at most ~100 times the file's size), is
inflated by streaming to at most its declared size (a
chunk that inflates beyond it is refused as damaged, without ever holding more), and only
then is split into records by ``mcap`` (CRC checked).
"""

from __future__ import annotations

import dataclasses
import io

from mcap.records import Chunk, McapRecord
from mcap.stream_reader import breakup_chunk

MAX_CHUNK_BYTES = 64 << 20  # the writer's chunks are 32 KiB, a lone big message a few MiB
MAX_RATIO = 100  # uncompressed / compressed beyond FREE_BYTES: the logs compress 3-10x
FREE_BYTES = 1 << 20  # a chunk may always inflate to this much


class ChunkError(ValueError):
    """A chunk that is not what it declares (too big, or inflating beyond its size)."""


def inflate(chunk: Chunk, limit: int = MAX_CHUNK_BYTES) -> bytes:
    """The chunk's records section, at most ``min(uncompressed_size, limit)`` bytes."""
    size = chunk.uncompressed_size
    if not 0 <= size <= limit:
        raise ChunkError(f"a chunk declares {size} uncompressed bytes, more than the "
                         f"{limit} a learnfly log's chunk can hold")
    if len(chunk.data) > limit:
        raise ChunkError(f"a chunk of {len(chunk.data)} bytes, more than {limit}")
    if chunk.compression and size > max(FREE_BYTES, MAX_RATIO * len(chunk.data)):
        raise ChunkError(f"a chunk declares {size} uncompressed bytes from "
                         f"{len(chunk.data)} compressed: more than {MAX_RATIO} times")
    if chunk.compression == "zstd":
        import zstandard

        reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data),
                                                            read_across_frames=True)
        data = reader.read(size + 1)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ChunkError(f"a chunk compressed with {chunk.compression[:40]!r} (zstd, lz4 or "
                         "none)")
    if len(data) != size:
        raise ChunkError(f"a chunk declares {size} uncompressed bytes but inflates to "
                         f"{'more' if len(data) > size else len(data)}")
    return bytes(data)


def records(chunk: Chunk, limit: int = MAX_CHUNK_BYTES) -> list[McapRecord]:
    """The records of ``chunk`` (CRC checked), never inflating more than it may."""
    plain = dataclasses.replace(chunk, compression="", data=inflate(chunk, limit))
    return breakup_chunk(plain, validate_crc=True)

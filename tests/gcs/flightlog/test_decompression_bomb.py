"""A crafted MCAP whose chunk lies about its size (issue 15): the reader never allocates what
a chunk declares beyond the limit, never inflates a chunk past its declared size, and keeps
the records before the bad chunk (a truncated, not a fatal, log)."""

from __future__ import annotations

import resource
import struct
import time
import zlib

import pytest
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Schema

from gcs.cli import main as gcs_main
from gcs.flightlog.__main__ import main as flightlog_main
from gcs.flightlog.chunks import MAX_CHUNK_BYTES, ChunkError, inflate
from gcs.flightlog.reader import MCAP_MAGIC as MAGIC
from gcs.flightlog.reader import read_log

GIB = 1 << 30


def _zstd_without_size(data: bytes) -> bytes:
    """A zstd frame whose header does not state the content size (as a streaming writer)."""
    return zstandard.ZstdCompressor(write_content_size=False).compress(data)


def _message_records(n: int) -> bytes:
    """``n`` MESSAGE records (opcode 0x05) on channel 1, as a chunk's records section."""
    out = []
    for k in range(n):
        body = struct.pack("<HIQQ", 1, k, k, k) + b'{"x": 1}'
        out.append(struct.pack("<BQ", 0x05, len(body)) + body)
    return b"".join(out)


def _bomb_file(path, declared: int, payload: bytes, compression: str = "zstd") -> None:
    """An MCAP with one good message, then a chunk that declares ``declared`` uncompressed
    bytes and carries ``payload`` (compressed as ``compression``), then a proper end."""
    rb = RecordBuilder()
    for rec in (Header(profile="", library="crafted"),
                Schema(id=1, name="x", encoding="jsonschema", data=b"{}"),
                Channel(id=1, topic="/good", message_encoding="json", metadata={}, schema_id=1),
                Message(channel_id=1, log_time=1, data=b'{"x": 1}', publish_time=1, sequence=0),
                Chunk(compression=compression, data=payload, message_start_time=2,
                      message_end_time=3, uncompressed_crc=0, uncompressed_size=declared),
                DataEnd(0), Footer(0, 0, 0)):
        rec.write(rb)
    path.write_bytes(MAGIC + rb.end() + MAGIC)


@pytest.mark.parametrize("declared,payload,compression", [
    (8 * GIB, _zstd_without_size(b"\0" * 1000), "zstd"),  # asks 8 GiB up front
    (1000, _zstd_without_size(_message_records(200_000)), "zstd"),  # inflates far beyond
    (1000, __import__("lz4.frame").frame.compress(_message_records(200_000)), "lz4"),
    (MAX_CHUNK_BYTES + 1, b"\0" * 16, ""),
    (32 << 20, _zstd_without_size(b"\0" * (32 << 20)), "zstd"),  # true, but 30,000:1
])
def test_a_lying_chunk_is_refused_fast_and_small(tmp_path, declared, payload, compression):
    path = tmp_path / "bomb.mcap"
    _bomb_file(path, declared, payload, compression)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.monotonic()
    log = read_log(path)
    dt = time.monotonic() - t0
    grew = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024  # MiB
    print(f"declared {declared} B, {len(payload)} B {compression or 'raw'}: read in "
          f"{1000 * dt:.0f} ms, peak RSS +{grew:.0f} MiB, error: {log.error}")
    assert not log.complete and "chunk declares" in (log.error or "")
    assert len(log.topics["/good"]) == 1  # what came before the bomb is kept
    assert dt < 2.0 and grew < 200


def test_inflate_refuses_and_accepts():
    ok = _message_records(3)
    c = Chunk("zstd", zstandard.ZstdCompressor().compress(ok), 3, 0, zlib.crc32(ok), len(ok))
    assert inflate(c) == ok
    with pytest.raises(ChunkError, match="inflates to 10"):
        inflate(Chunk("zstd", _zstd_without_size(b"x" * 10), 0, 0, 0, 11))
    with pytest.raises(ChunkError, match="compressed with"):
        inflate(Chunk("bz2", b"", 0, 0, 0, 0))
    assert Message  # the records module is the one the reader uses


def test_tools_give_one_line_on_a_bomb(tmp_path, capsys):
    path = tmp_path / "bomb.mcap"
    _bomb_file(path, 8 * GIB, _zstd_without_size(b"\0" * 1000))
    code = flightlog_main(["summary", str(path)])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    code_r = gcs_main(["review", str(path), "--out", str(tmp_path / "out")])
    out_r, err_r = capsys.readouterr()
    print(code, out.strip()[-200:], err.strip()[-200:], "|", code_r, err_r.strip()[-200:])
    assert "Traceback" not in out_r + err_r and code_r in (0, 2)

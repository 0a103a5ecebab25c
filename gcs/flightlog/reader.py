"""Reading a run log back, including a truncated one (``kill -9``, power loss, disk full).

The reader never uses the summary section: it streams the records from the start with
``mcap``'s non-seeking :class:`~mcap.stream_reader.StreamReader` (docs/flightlog.md), checks
each chunk's CRC, decodes the messages in file order (no log-time ordering), and stops
cleanly at the first record that is cut or damaged. :class:`LogData` says how far it got:
``complete`` (the footer was read), ``bytes_ok`` (end of the last good record),
``last_log_time_ns`` and ``error``.

Protobuf channels (the Foxglove schemas) are decoded with ``mcap-protobuf-support`` and
turned into plain dicts (a ``google.protobuf.Timestamp`` becomes integer nanoseconds);
JSON channels are parsed with :mod:`json`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

from gcs.flightlog import schemas as sch
from learnfly.records import IterationRecord, RecordError


def _pb_to_dict(msg: Any) -> Any:
    """Protobuf message -> dict with every field (defaults included), Timestamp -> ns."""
    d = msg.DESCRIPTOR
    if d.full_name == "google.protobuf.Timestamp":
        return int(msg.seconds) * 1_000_000_000 + int(msg.nanos)
    out: dict[str, Any] = {}
    for f in d.fields:
        v = getattr(msg, f.name)
        repeated = getattr(f, "is_repeated", None)
        repeated = repeated if repeated is not None else f.label == f.LABEL_REPEATED
        if f.message_type is not None:
            out[f.name] = [_pb_to_dict(x) for x in v] if repeated else _pb_to_dict(v)
        elif f.enum_type is not None:
            name = f.enum_type.values_by_number.get(v)
            out[f.name] = name.name if name is not None else int(v)
        else:
            out[f.name] = list(v) if repeated else v
    return out


@dataclass
class TopicData:
    """The decoded messages of one topic, in file order."""

    topic: str
    schema_name: str
    encoding: str
    log_time_ns: np.ndarray
    messages: list[dict[str, Any]]
    schema_data: bytes = b""  # the channel's schema as stored (JSON schema text for JSON)

    def __len__(self) -> int:
        return len(self.messages)

    @property
    def t(self) -> np.ndarray:
        """Log time, sim seconds."""
        return self.log_time_ns / 1e9

    def field(self, path: str) -> np.ndarray:
        """Stack one field over the messages; ``path`` is dotted (``"pose.position.x"``)."""
        keys = path.split(".")
        vals = []
        for m in self.messages:
            v: Any = m
            for k in keys:
                v = v[k]
            vals.append(v)
        return np.asarray(vals)

    def poses(self) -> dict[str, np.ndarray]:
        """A PoseInFrame topic as arrays: ``stamp`` (s), ``position`` (N, 3),
        ``quaternion`` (N, 4) ``[w, x, y, z]``, ``t`` (log time, s)."""
        if self.schema_name != "foxglove.PoseInFrame":
            raise ValueError(f"{self.topic}: schema {self.schema_name}, not a PoseInFrame")
        p = [m["pose"]["position"] for m in self.messages]
        q = [m["pose"]["orientation"] for m in self.messages]
        return {"t": self.t,
                "stamp": np.array([m["timestamp"] for m in self.messages]) / 1e9,
                "position": np.array([[a["x"], a["y"], a["z"]] for a in p]).reshape(-1, 3),
                "quaternion": np.array([[a["w"], a["x"], a["y"], a["z"]]
                                        for a in q]).reshape(-1, 4)}


@dataclass
class LogData:
    """Everything :func:`read_log` recovered from one file."""

    path: Path
    size: int
    topics: dict[str, TopicData]
    metadata: dict[str, dict[str, str]]
    complete: bool  # the footer was reached: the file was closed cleanly
    bytes_ok: int  # end offset of the last record read intact
    error: str | None  # why reading stopped early (None when complete)
    chunks: list[tuple[int, int]] = field(default_factory=list)  # (uncompressed, messages)

    def __getitem__(self, topic: str) -> TopicData:
        return self.topics[topic]

    def __contains__(self, topic: str) -> bool:
        return topic in self.topics

    @property
    def n_messages(self) -> int:
        return sum(len(t) for t in self.topics.values())

    @property
    def first_log_time_ns(self) -> int | None:
        ts = [int(t.log_time_ns.min()) for t in self.topics.values() if len(t)]
        return min(ts) if ts else None

    @property
    def last_log_time_ns(self) -> int | None:
        """Newest log time recovered (sim ns): how far the reader got."""
        ts = [int(t.log_time_ns.max()) for t in self.topics.values() if len(t)]
        return max(ts) if ts else None

    def iterations(self) -> list[dict[str, Any]]:
        """The ``/iteration`` records (dicts with ``t``, ``j``, ``phase`` and the data)."""
        it = self.topics.get(sch.ITERATION_TOPIC)
        return list(it.messages) if it is not None else []

    def summary(self) -> list[dict[str, Any]]:
        """One row per topic: schema, count, first/last log time (s), mean rate (Hz)."""
        rows = []
        for name in sorted(self.topics):
            td = self.topics[name]
            n = len(td)
            t0 = float(td.t.min()) if n else float("nan")
            t1 = float(td.t.max()) if n else float("nan")
            rate = (n - 1) / (t1 - t0) if n > 1 and t1 > t0 else float("nan")
            rows.append({"topic": name, "schema": td.schema_name, "encoding": td.encoding,
                         "count": n, "t0": t0, "t1": t1, "rate_hz": rate})
        return rows


def read_log(path: str | Path, topics: set[str] | None = None) -> LogData:
    """Read a run log, complete or truncated; never raises on a damaged tail.

    Parameters
    ----------
    path : path of the ``.mcap`` file.
    topics : only decode these topics (all when None).
    """
    path = Path(path)
    size = path.stat().st_size
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[Channel, Any]] = {}
    times: dict[str, list[int]] = {}
    msgs: dict[str, list[Any]] = {}
    metadata: dict[str, dict[str, str]] = {}
    chunks: list[tuple[int, int]] = []
    factory = DecoderFactory()
    complete, error, bytes_ok = False, None, 0

    def on_record(r: Any) -> None:
        if isinstance(r, Schema):
            schemas[r.id] = r
        elif isinstance(r, Channel):
            srec = schemas.get(r.schema_id)
            if r.message_encoding == "json":
                dec = json.loads
            else:
                dec = factory.decoder_for(r.message_encoding, srec)
                pb = dec
                dec = (lambda b, pb=pb: _pb_to_dict(pb(b))) if pb is not None else None
            channels[r.id] = (r, dec)
            if topics is None or r.topic in topics:
                times.setdefault(r.topic, [])
                msgs.setdefault(r.topic, [])
        elif isinstance(r, Message):
            ch, dec = channels[r.channel_id]
            if topics is not None and ch.topic not in topics:
                return
            times[ch.topic].append(r.log_time)
            msgs[ch.topic].append(dec(r.data) if dec is not None else r.data)

    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    inner = breakup_chunk(rec, validate_crc=True)  # raises on a cut chunk
                    chunks.append((rec.uncompressed_size,
                                   sum(isinstance(x, Message) for x in inner)))
                    for r in inner:
                        on_record(r)
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Footer):
                    complete = True
                else:
                    on_record(rec)
                bytes_ok = f.tell()
        except Exception as exc:  # a cut file fails in many ways (EOF, CRC, zstd): stop
            error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            complete = False

    out: dict[str, TopicData] = {}
    for topic, ts in times.items():
        ch = next(c for c, _ in channels.values() if c.topic == topic)
        srec = schemas.get(ch.schema_id)
        out[topic] = TopicData(topic, srec.name if srec else "", ch.message_encoding,
                               np.asarray(ts, dtype=np.int64), msgs[topic],
                               bytes(srec.data) if srec else b"")
    return LogData(path, size, out, metadata, complete, bytes_ok, error, chunks)


def read_iterations(path: str | Path) -> list[dict[str, Any]]:
    """The iteration records of a run as logged (dicts), truncated files too."""
    return read_log(path, topics={sch.ITERATION_TOPIC}).iterations()


class LogError(ValueError):
    """A log that lacks what was asked of it, or holds a malformed record."""


def iteration_records(path: str | Path) -> list[IterationRecord]:
    """The ``/iteration`` records of a run, validated into
    :class:`learnfly.records.IterationRecord` (truncated files too).

    Raises
    ------
    LogError
        naming the record (index, sim time, trial) and the field that is missing,
        mistyped, mis-sized or not finite.
    """
    out = []
    for i, d in enumerate(read_iterations(path)):
        try:
            out.append(IterationRecord.from_dict(d))
        except RecordError as exc:
            t = d.get("t") if isinstance(d, dict) else None
            j = d.get("j") if isinstance(d, dict) else None
            raise LogError(f"{path}: {sch.ITERATION_TOPIC} record #{i} (t = {t!r:.20}, "
                           f"j = {j!r:.20}): {exc}") from None
    return out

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
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from gcs.flightlog import schemas as sch
from gcs.flightlog.chunks import records as chunk_records
from learnfly.records import IterationRecord, RecordError

MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogError(ValueError):
    """A log that lacks what was asked of it, or holds a malformed record: the message is
    one line naming the file."""


def check_file(path: Path) -> int:
    """The size of ``path`` if it can be an MCAP file; :class:`LogError` if it is missing,
    a directory, empty or does not start with the MCAP magic."""
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if path.is_dir():
        raise LogError(f"{path}: is a directory, not an MCAP log (give RUN_DIR/run.mcap)")
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise LogError(f"{path}: cannot be read ({exc.strerror})") from None
    if size == 0:
        raise LogError(f"{path}: is empty (0 bytes), not an MCAP log")
    if not MCAP_MAGIC.startswith(head):
        raise LogError(f"{path}: is not an MCAP file (starts with {head!r}, an MCAP file with "
                       f"{MCAP_MAGIC!r})")
    if len(head) < len(MCAP_MAGIC):
        raise LogError(f"{path}: holds only {size} bytes, cut inside the MCAP magic: no record")
    return size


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
    undecodable: dict[str, int] = field(default_factory=dict)  # topic -> messages skipped

    @property
    def is_learnfly(self) -> bool:
        """Written by :class:`~gcs.flightlog.FlightLog` (its ``run`` metadata or topics)."""
        return "run" in self.metadata or sch.PROVENANCE_TOPIC in self.topics or \
            sch.ITERATION_TOPIC in self.topics

    def truncation(self) -> str | None:
        """``"truncated at t = 12.345 s (sim time) ..."`` for a cut log; None if complete."""
        if self.complete:
            return None
        t = self.last_log_time_ns
        at = f"t = {t / 1e9:.3f} s (sim time)" if t is not None else "the start (no message)"
        return f"{self.path}: truncated at {at}: read {self.bytes_ok} of {self.size} bytes " \
               f"({self.error})"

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
    size = check_file(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[Channel, Any]] = {}
    times: dict[str, list[int]] = {}
    msgs: dict[str, list[Any]] = {}
    metadata: dict[str, dict[str, str]] = {}
    chunks: list[tuple[int, int]] = []
    factory = DecoderFactory()
    complete, error, bytes_ok = False, None, 0
    undecodable: dict[str, int] = {}

    def on_record(r: Any) -> None:
        if isinstance(r, Schema):
            schemas[r.id] = r
        elif isinstance(r, Channel):
            srec = schemas.get(r.schema_id)
            if r.message_encoding == "json":
                dec = json.loads
            else:
                try:
                    pb = factory.decoder_for(r.message_encoding, srec)
                except Exception:  # noqa: BLE001 - a foreign or damaged schema: keep raw bytes
                    pb = None
                dec = (lambda b, pb=pb: _pb_to_dict(pb(b))) if pb is not None else None
            channels[r.id] = (r, dec)
            if topics is None or r.topic in topics:
                times.setdefault(r.topic, [])
                msgs.setdefault(r.topic, [])
        elif isinstance(r, Message):
            ch, dec = channels.get(r.channel_id, (None, None))
            if ch is None:
                undecodable["<no channel>"] = undecodable.get("<no channel>", 0) + 1
                return
            if topics is not None and ch.topic not in topics:
                return
            try:
                value = dec(r.data) if dec is not None else r.data
            except Exception:  # noqa: BLE001 - one bad message is skipped and counted
                undecodable[ch.topic] = undecodable.get(ch.topic, 0) + 1
                return
            times[ch.topic].append(r.log_time)
            msgs[ch.topic].append(value)

    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    inner = chunk_records(rec)  # raises on a cut chunk or a bomb (issue 15)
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
    return LogData(path, size, out, metadata, complete, bytes_ok, error, chunks, undecodable)


def read_run_log(path: str | Path, topics: set[str] | None = None) -> LogData:
    """:func:`read_log` of a learnfly run log; :class:`LogError` (one line) for a file that
    is missing, a directory, empty, not MCAP, or an MCAP file some other program wrote."""
    log = read_log(path, topics)
    if not log.is_learnfly:
        names = ", ".join(sorted(log.topics)[:5]) or "none"
        raise LogError(f"{log.path}: is an MCAP file but not a learnfly run log (no 'run' "
                       f"metadata, no {sch.ITERATION_TOPIC}; channels: {names})")
    return log


def read_iterations(path: str | Path) -> list[dict[str, Any]]:
    """The iteration records of a run as logged (dicts), truncated files too."""
    return read_run_log(path, topics={sch.ITERATION_TOPIC}).iterations()


def iteration_records(path: str | Path, log: LogData | None = None) -> list[IterationRecord]:
    """The ``/iteration`` records of a run (or of ``log``, already read), validated into
    :class:`learnfly.records.IterationRecord` (truncated files too).

    Raises
    ------
    LogError
        for a file that is not a learnfly log, and naming the record (index, sim time,
        trial) and the field that is missing, mistyped, mis-sized or not finite.
    """
    if log is None:
        log = read_run_log(path, topics={sch.ITERATION_TOPIC})
    out = []
    for i, d in enumerate(log.iterations()):
        try:
            out.append(IterationRecord.from_dict(d))
        except RecordError as exc:
            t = d.get("t") if isinstance(d, dict) else None
            j = d.get("j") if isinstance(d, dict) else None
            raise LogError(f"{path}: {sch.ITERATION_TOPIC} record #{i} (t = {t!r:.20}, "
                           f"j = {j!r:.20}): {exc}") from None
    return out

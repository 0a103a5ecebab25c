"""A minimal ULog writer: the file format PX4's logger writes (``.ulg``), as its spec
(PX4 user guide, "ULog File Format", version 1) defines it.

A file is a 16-byte header (magic ``ULog``, ``01 12 35``, version 1, the start time in µs),
the definitions (flag bits ``B``, formats ``F``, information ``I``, parameters ``P``) and
the data (subscriptions ``A``, data ``D``, logged strings ``L``, syncs ``S``). Every
message is ``uint16 size, uint8 type, payload`` (little endian); data messages are the
format's fields packed without padding, ``uint64_t timestamp`` (µs) first. Pure: it writes
bytes to a binary stream and keeps no clock.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import BinaryIO

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
SYNC_MAGIC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])

# ULog type name -> struct code (the spec's basic types)
_CODES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
          "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
          "bool": "?", "char": "c"}


@dataclass(frozen=True)
class Topic:
    """A logged topic: its name, its fields ``(type, name)`` with ``type`` a basic type or
    ``type[N]``, ``timestamp`` first, and the logging interval in s of sim time."""

    name: str
    fields: tuple[tuple[str, str], ...]
    interval: float

    def __post_init__(self):
        if not self.fields or self.fields[0] != ("uint64_t", "timestamp"):
            raise ValueError(f"topic {self.name}: the first field must be uint64_t timestamp")
        for ftype, _ in self.fields:
            base = ftype.split("[")[0]
            if base not in _CODES:
                raise ValueError(f"topic {self.name}: field type {ftype!r} is not a ULog "
                                 f"basic type ({', '.join(_CODES)})")

    @property
    def format(self) -> str:
        """The ``F`` message text, e.g. ``vehicle_attitude:uint64_t timestamp;float[4] q;``."""
        return self.name + ":" + "".join(f"{t} {n};" for t, n in self.fields)

    @property
    def struct(self) -> struct.Struct:
        code = "<"
        for ftype, _ in self.fields:
            base, _, rest = ftype.partition("[")
            code += (rest.rstrip("]") if rest else "") + _CODES[base]
        return struct.Struct(code)


class UlogWriter:
    """Writes one ULog file to ``stream``: :meth:`header` first, then definitions, then
    :meth:`subscribe` and :meth:`data`. Counts the bytes written (``size``)."""

    def __init__(self, stream: BinaryIO):
        self.stream = stream
        self.size = 0
        self._ids: dict[str, tuple[int, struct.Struct]] = {}
        self._data_started = False

    def _put(self, kind: bytes, payload: bytes) -> None:
        if len(payload) > 0xFFFF:
            raise ValueError(f"ULog message {kind!r} of {len(payload)} bytes (at most 65535)")
        raw = struct.pack("<HB", len(payload), kind[0]) + payload
        self.stream.write(raw)
        self.size += len(raw)

    # ---- definitions ------------------------------------------------------------------
    def header(self, t_us: int) -> None:
        """The file header and the flag bits (no compat / incompat flags, no appended data)."""
        raw = MAGIC + bytes([VERSION]) + struct.pack("<Q", t_us)
        self.stream.write(raw)
        self.size += len(raw)
        self._put(b"B", bytes(16) + bytes(24))

    def info(self, name: str, value: str | int | float) -> None:
        """An ``I`` message: ``char[N]`` for text, ``int32_t`` for ints, ``float`` else."""
        self._put(b"I", _key_value(name, value))

    def parameter(self, name: str, value: int | float) -> None:
        """A ``P`` message (``int32_t`` or ``float``, as PX4's parameters)."""
        self._put(b"P", _key_value(name, value))

    def format(self, topic: Topic) -> None:
        self._put(b"F", topic.format.encode())

    # ---- data -------------------------------------------------------------------------
    def subscribe(self, topic: Topic, multi_id: int = 0) -> None:
        """An ``A`` message: ``topic`` gets the next message id."""
        msg_id = len(self._ids)
        self._ids[topic.name] = (msg_id, topic.struct)
        self._put(b"A", struct.pack("<BH", multi_id, msg_id) + topic.name.encode())

    def data(self, name: str, values: Sequence) -> None:
        """A ``D`` message of a subscribed topic: ``values`` flattened in field order."""
        msg_id, packer = self._ids[name]
        self._put(b"D", struct.pack("<H", msg_id) + packer.pack(*values))

    def text(self, level: int, t_us: int, message: str) -> None:
        """An ``L`` message: ``level`` 0 (emergency) to 7 (debug), as ASCII '0'-'7'
        (PX4's logger and pyulog)."""
        self._put(b"L", struct.pack("<BQ", 0x30 + min(max(level, 0), 7), t_us)
                  + message.encode("utf-8", errors="replace")[:1000])

    def sync(self) -> None:
        self._put(b"S", SYNC_MAGIC)


def _key_value(name: str, value: str | int | float) -> bytes:
    if isinstance(value, str):
        raw = value.encode("utf-8", errors="replace")[:255]
        key = f"char[{len(raw)}] {name}".encode()
    elif isinstance(value, bool | int):
        raw, key = struct.pack("<i", int(value)), f"int32_t {name}".encode()
    else:
        raw, key = struct.pack("<f", float(value)), f"float {name}".encode()
    if len(key) > 255:
        raise ValueError(f"ULog key {name!r} is longer than 255 bytes")
    return bytes([len(key)]) + key + raw

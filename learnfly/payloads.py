"""Versioned binary payloads of the Zenoh contracts (``docs/contracts.md``).

Every payload starts with a two-byte header: **schema id** (u8) and **schema version**
(u8), then the fields of that schema's struct layout, little endian, no padding. A
decoder looks the pair up in :data:`REGISTRY` and refuses what it does not know, naming
the id, the version and the size, so that a producer and a consumer of different versions
fail loudly instead of misreading bytes. A new version of a schema is a new registry
entry; old versions stay decodable. Field tables, units and frames are in
``docs/contracts.md``.

::

    raw = encode(TRUTH, t=1.25, position=(0, 0, -2), ...)
    schema, fields = decode(raw)          # -> (TRUTH, {"t": 1.25, ...})
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from functools import cached_property
from typing import Any

HEADER = struct.Struct("<BB")


class PayloadError(ValueError):
    """A payload that cannot be encoded or decoded with the registered schemas.

    ``reason`` classifies a refused input for the drop counts (:mod:`learnfly.intake`):
    ``decode``, ``size``, ``range``, ``fields``, ``future``, ``past``.
    """

    def __init__(self, message: str, reason: str = "decode"):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class Field:
    name: str
    fmt: str  # struct code of one element: "d" f64, "f" f32, "B" u8, "I" u32, ...
    count: int = 1  # > 1: a fixed-length vector
    unit: str = ""
    meaning: str = ""
    limit: float | None = None  # decode refuses a value not finite or with |v| > limit


@dataclass(frozen=True)
class Schema:
    """One struct layout: ``schema_id`` and ``version`` select it on the wire."""

    name: str
    schema_id: int
    version: int
    fields: tuple[Field, ...]

    @cached_property
    def struct(self) -> struct.Struct:
        """The fields' layout, little endian (built once: a schema never changes)."""
        return struct.Struct("<" + "".join(f"{f.count}{f.fmt}" for f in self.fields))

    @cached_property
    def size(self) -> int:
        return HEADER.size + self.struct.size


REGISTRY: dict[tuple[int, int], Schema] = {}


def register(schema: Schema) -> Schema:
    key = (schema.schema_id, schema.version)
    if key in REGISTRY and REGISTRY[key] != schema:
        raise PayloadError(f"schema id {schema.schema_id} version {schema.version} is already "
                           f"registered as {REGISTRY[key].name!r}")
    REGISTRY[key] = schema
    return schema


def encode(schema: Schema, **values: Any) -> bytes:
    """Pack ``values`` (one per field; vectors as sequences) behind the header."""
    flat: list[Any] = []
    for f in schema.fields:
        if f.name not in values:
            raise PayloadError(f"{schema.name} v{schema.version}: field {f.name!r} missing")
        v = values.pop(f.name)
        if f.count == 1:
            flat.append(v)
        else:
            v = list(v)
            if len(v) != f.count:
                raise PayloadError(f"{schema.name}: field {f.name!r} has {len(v)} elements, "
                                   f"expected {f.count}")
            flat.extend(v)
    if values:
        raise PayloadError(f"{schema.name}: unknown fields {sorted(values)}")
    try:
        return HEADER.pack(schema.schema_id, schema.version) + schema.struct.pack(*flat)
    except struct.error as exc:
        raise PayloadError(f"{schema.name}: {exc}") from exc


def decode(raw: bytes) -> tuple[Schema, dict[str, Any]]:
    """Unpack a payload; vectors come back as tuples."""
    if len(raw) < HEADER.size:
        raise PayloadError(f"payload of {len(raw)} bytes is shorter than the 2-byte header")
    sid, ver = HEADER.unpack_from(raw)
    schema = REGISTRY.get((sid, ver))
    if schema is None:
        raise PayloadError(f"unknown payload schema id {sid} version {ver} ({len(raw)} bytes)")
    if len(raw) != schema.size:
        raise PayloadError(f"{schema.name} v{ver}: {len(raw)} bytes, expected {schema.size}")
    flat = schema.struct.unpack_from(raw, HEADER.size)
    out: dict[str, Any] = {}
    i = 0
    for f in schema.fields:
        values = flat[i:i + f.count]
        if f.limit is not None and not all(math.isfinite(v) and abs(v) <= f.limit
                                           for v in values):
            raise PayloadError(f"{schema.name}: {f.name} = {values}, must be finite with "
                               f"|{f.name}| <= {f.limit:g} {f.unit}", reason="range")
        out[f.name] = values[0] if f.count == 1 else tuple(values)
        i += f.count
    return schema, out


def check_quaternion(name: str, q: tuple[float, ...]) -> None:
    """A unit quaternion to f32 precision (norm in [0.99, 1.01]); :class:`PayloadError`."""
    n2 = sum(v * v for v in q)
    if not (math.isfinite(n2) and 0.98 <= n2 <= 1.02):
        raise PayloadError(f"{name}: quaternion {q} has norm {math.sqrt(n2) if n2 >= 0 else n2:g}"
                           ", must be a unit quaternion", reason="range")


# ---- schemas ----------------------------------------------------------------------------
MAX_TIME = 1.0e9  # s of sim time (31 years): beyond is garbage, not a time stamp
TRUTH = register(Schema("world.truth", 1, 1, (
    Field("t", "d", 1, "s", "sim time of the state", MAX_TIME),
    Field("position", "f", 3, "m", "position of the body origin, world NED", 1.0e4),
    Field("quaternion", "f", 4, "-", "attitude body FRD -> world NED, [w, x, y, z]", 1.01),
    Field("velocity", "f", 3, "m/s", "velocity, world NED", 200.0),
    Field("rates", "f", 3, "rad/s", "body rates, FRD", 200.0),
    Field("flags", "B", 1, "bits", "bit 0: on the ground; bit 1: armed", 3),
)))
TRUTH_ON_GROUND, TRUTH_ARMED = 1, 2


def encode_truth(t: float, position, quaternion, velocity, rates, on_ground: bool,
                 armed: bool) -> bytes:
    if not math.isfinite(t):
        raise PayloadError(f"world.truth: t = {t} must be finite")
    flags = (TRUTH_ON_GROUND if on_ground else 0) | (TRUTH_ARMED if armed else 0)
    return encode(TRUTH, t=t, position=position, quaternion=quaternion, velocity=velocity,
                  rates=rates, flags=flags)

"""PARAM protocol encoding (pure): PX4 sends INT32 values bytewise (the int32 bits copied
into the float field, ``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``) and REAL32 as
floats."""

from __future__ import annotations

import math
import struct

from learnfly.px4 import DECLARATIONS, PARAM_TYPE_INT32, PARAM_TYPE_REAL32


def encode_value(name: str, value: float) -> tuple[float, int]:
    """(param_value field, param_type) for a stored value."""
    decl = DECLARATIONS[name]
    if decl.kind == "INT32":
        return struct.unpack("<f", struct.pack("<i", int(value)))[0], PARAM_TYPE_INT32
    return float(value), PARAM_TYPE_REAL32


def decode_value(name: str, field: float, param_type: int) -> float:
    """The value a PARAM_SET means. For an INT32 parameter a bytewise value is decoded;
    a client that casts instead (sends 3.0 for 3) is understood too when the bytewise
    reading is not an integer the parameter can take."""
    decl = DECLARATIONS[name]
    if decl.kind != "INT32":
        return float(field)
    if math.isfinite(field) and field == int(field) and decl.min <= field <= decl.max \
            and param_type != PARAM_TYPE_INT32:
        return float(field)
    as_int = struct.unpack("<i", struct.pack("<f", field))[0]
    if decl.min <= as_int <= decl.max:
        return float(as_int)
    if math.isfinite(field) and field == int(field):
        return float(field)
    return float(as_int)


def param_id(raw) -> str:
    """The name in a PARAM_* message's 16-char id field (bytes or str, NUL padded)."""
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0].strip()


__all__ = ["encode_value", "decode_value", "param_id", "PARAM_TYPE_INT32", "PARAM_TYPE_REAL32"]

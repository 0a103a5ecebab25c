"""Arena messages between the GCS and the FCC (keys: :mod:`learnfly.keys`).

* ``learnfly/mocap/<body>/pose`` -- binary (``learnfly.payloads`` registry), 100-240 Hz;
* ``learnfly/fcc/<veh>/command`` -- JSON, on demand (and a 10 Hz heartbeat);
* ``learnfly/fcc/<veh>/status`` -- JSON, 20 Hz: FCU digest, FCC state, controller internals;
* ``learnfly/fcc/<veh>/setpoint`` -- JSON, 20 Hz: every set-point sent, with (j, k), for the
  learning (the applied U_j, not the intended one).

JSON messages carry ``"v"`` (schema version) and ``"t"`` (sim time, s).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from learnfly.payloads import Field, PayloadError, Schema, decode, encode, register

MOCAP = register(Schema("mocap.pose", 2, 1, (
    Field("capture_time", "d", 1, "s", "sim time of the camera exposure"),
    Field("position", "f", 3, "m", "rigid-body position, world NED"),
    Field("quaternion", "f", 4, "-", "attitude body FRD -> world NED, [w, x, y, z]"),
    Field("valid", "B", 1, "bool", "1 when the body is tracked"),
)))
JSON_VERSION = 1


def encode_mocap(capture_time: float, position, quaternion, valid: bool = True) -> bytes:
    if not math.isfinite(capture_time):
        raise PayloadError(f"mocap.pose: capture_time = {capture_time} must be finite")
    return encode(MOCAP, capture_time=capture_time, position=position, quaternion=quaternion,
                  valid=1 if valid else 0)


def decode_mocap(raw: bytes) -> dict[str, Any]:
    schema, values = decode(raw)
    if schema is not MOCAP:
        raise PayloadError(f"expected mocap.pose, got {schema.name}")
    return values


def plain(value: Any) -> Any:
    """``value`` with NumPy arrays and scalars as plain Python lists and numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value


def encode_json(t: float, body: dict[str, Any]) -> bytes:
    """A versioned JSON message; NaN/inf become null (JSON has neither)."""
    msg = {"v": JSON_VERSION, "t": t, **plain(body)}
    return json.dumps(_nan_to_none(msg), allow_nan=False).encode()


def _nan_to_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    return value


def decode_json(raw: bytes) -> dict[str, Any]:
    try:
        msg = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as exc:
        raise PayloadError(f"not a JSON message: {exc}") from exc
    if not isinstance(msg, dict) or msg.get("v") != JSON_VERSION:
        raise PayloadError(f"JSON message without version {JSON_VERSION}: {str(msg)[:80]}")
    return msg


def receive(sample, decoder: Callable[[bytes], dict[str, Any]], what: str,
            log: logging.Logger) -> dict[str, Any] | None:
    """Decode a Zenoh sample's payload; a bad one is logged (naming ``what``) and dropped."""
    try:
        return decoder(bytes(sample.payload.to_bytes()))
    except PayloadError as exc:
        log.warning("bad %s message: %s", what, exc)
        return None


def decode_truth(raw: bytes) -> dict[str, Any]:
    from learnfly.payloads import TRUTH

    schema, values = decode(raw)
    if schema is not TRUTH:
        raise PayloadError(f"expected world.truth, got {schema.name}")
    return values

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

from learnfly.intake import DROPS, Drops
from learnfly.payloads import (
    MAX_TIME,
    Field,
    PayloadError,
    Schema,
    check_quaternion,
    decode,
    encode,
    register,
)

MOCAP = register(Schema("mocap.pose", 2, 1, (
    Field("capture_time", "d", 1, "s", "sim time of the camera exposure", MAX_TIME),
    Field("position", "f", 3, "m", "rigid-body position, world NED"),
    Field("quaternion", "f", 4, "-", "attitude body FRD -> world NED, [w, x, y, z]"),
    Field("valid", "B", 1, "bool", "1 when the body is tracked"),
)))
JSON_VERSION = 1
MAX_JSON_BYTES = 8 << 20  # a 100,000-row set-point table is ~6 MB of JSON
MAX_BINARY_BYTES = 1024
MAX_MOCAP_POSITION = 1.0e3  # m from the arena origin
WINDOW = (5.0, 1.0)  # s: a stamp older than now - 5 s or newer than now + 1 s is dropped


def encode_mocap(capture_time: float, position, quaternion, valid: bool = True) -> bytes:
    if not math.isfinite(capture_time):
        raise PayloadError(f"mocap.pose: capture_time = {capture_time} must be finite")
    return encode(MOCAP, capture_time=capture_time, position=position, quaternion=quaternion,
                  valid=1 if valid else 0)


def decode_mocap(raw: bytes) -> dict[str, Any]:
    """A mocap frame: ``capture_time`` finite, ``valid`` 0 or 1; a tracked frame (valid 1)
    has a finite position within 1 km and a unit quaternion."""
    schema, values = decode(raw)
    if schema is not MOCAP:
        raise PayloadError(f"expected mocap.pose, got {schema.name}", reason="fields")
    if values["valid"] not in (0, 1):
        raise PayloadError(f"mocap.pose: valid = {values['valid']}, must be 0 or 1",
                           reason="range")
    if values["valid"]:
        p = values["position"]
        if not all(math.isfinite(v) and abs(v) <= MAX_MOCAP_POSITION for v in p):
            raise PayloadError(f"mocap.pose: position = {p}, must be finite within "
                               f"{MAX_MOCAP_POSITION:g} m", reason="range")
        check_quaternion("mocap.pose", values["quaternion"])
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


def _no_constant(name: str) -> Any:
    raise PayloadError(f"JSON constant {name} (not finite)", reason="range")


def _short_int(text: str) -> int:
    if len(text) > 20:
        raise PayloadError(f"integer of {len(text)} digits", reason="range")
    return int(text)


def decode_json(raw: bytes) -> dict[str, Any]:
    """A versioned JSON object of at most :data:`MAX_JSON_BYTES`, without NaN / Infinity
    constants or integers over 20 digits, whose ``t`` (if any) is a finite number."""
    if len(raw) > MAX_JSON_BYTES:
        raise PayloadError(f"JSON message of {len(raw)} bytes, more than {MAX_JSON_BYTES}",
                           reason="size")
    try:
        msg = json.loads(raw, parse_constant=_no_constant, parse_int=_short_int)
    except PayloadError:
        raise
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise PayloadError(f"not a JSON message: {str(exc)[:120]}") from exc
    if not isinstance(msg, dict) or msg.get("v") != JSON_VERSION:
        raise PayloadError(f"JSON message without version {JSON_VERSION}: {str(msg)[:80]}",
                           reason="fields")
    t = msg.get("t")
    if t is not None and (isinstance(t, bool) or not isinstance(t, int | float)
                          or not math.isfinite(t) or abs(t) > MAX_TIME):
        raise PayloadError(f"JSON message with t = {t!r:.40}, must be a finite sim time",
                           reason="range")
    return msg


def stamp_of(m: dict[str, Any]) -> float | None:
    """The sim time a decoded message is stamped with (``capture_time`` or ``t``)."""
    t = m.get("capture_time", m.get("t"))
    return float(t) if isinstance(t, int | float) and not isinstance(t, bool) else None


def receive(sample, decoder: Callable[[bytes], dict[str, Any]], what: str,
            log: logging.Logger, *,
            now: Callable[[], float | tuple[float, float]] | float | None = None,
            window: tuple[float, float] = WINDOW,
            drops: Drops | None = None) -> dict[str, Any] | None:
    """Decode a Zenoh sample's payload, or drop it (None): never raises.

    A dropped message is counted in ``drops`` (default :data:`learnfly.intake.DROPS`) per
    key (the sample's key expression, else ``what``) and reason, and logged at most once per
    key and reason per second. Given ``now`` (the receiver's sim time, or a function giving
    it), a message stamped before ``now - window[0]`` or after ``now + window[1]`` is
    dropped (reasons ``past`` / ``future``), so that no input can move the receiver's clock;
    while ``now`` is not finite (no clock yet) stamps are not compared. ``now`` may also give
    a pair ``(newest, horizon)`` (:meth:`learnfly.clock.SimClock.window_refs`): the past is
    then judged against the newest accepted stamp and the future against the horizon, so
    neither a stall of the receiver nor one of the sender makes honest stamps look wrong.
    """
    drops = DROPS if drops is None else drops
    key = what
    try:
        key = str(getattr(sample, "key_expr", what))[:128]
        raw = bytes(sample.payload.to_bytes())
        limit = MAX_BINARY_BYTES if decoder in (decode_mocap, decode_truth) else MAX_JSON_BYTES
        if len(raw) > limit:
            raise PayloadError(f"{what}: payload of {len(raw)} bytes, more than {limit}",
                               reason="size")
        m = decoder(raw)
        t_now = now() if callable(now) else now
        lo, hi = t_now if isinstance(t_now, tuple) else (t_now, t_now)
        t = stamp_of(m)
        if t is not None and hi is not None and math.isfinite(hi) and t > hi + window[1]:
            raise PayloadError(f"{what}: stamp {t:.3f} s is {t - hi:.3f} s after the "
                               f"receiver's clock {hi:.3f} s", reason="future")
        if t is not None and lo is not None and math.isfinite(lo) and t < lo - window[0]:
            raise PayloadError(f"{what}: stamp {t:.3f} s is {lo - t:.3f} s before the "
                               f"receiver's clock {lo:.3f} s", reason="past")
        return m
    except PayloadError as exc:
        drops.drop(key, exc.reason, str(exc), log)
    except Exception as exc:  # noqa: BLE001 - a callback must survive any input
        drops.drop(key, "error", f"{type(exc).__name__}: {exc}", log)
    return None


def decode_truth(raw: bytes) -> dict[str, Any]:
    from learnfly.payloads import TRUTH

    schema, values = decode(raw)
    if schema is not TRUTH:
        raise PayloadError(f"expected world.truth, got {schema.name}", reason="fields")
    check_quaternion("world.truth", values["quaternion"])
    return values

"""Typed GCS -> FCC commands (``learnfly/fcc/<veh>/command``), validated once, here.

Each command is a frozen dataclass; :func:`encode` puts one on the wire as a versioned JSON
message ``{"v": 1, "t": <sim time>, "cmd": <kind>, ...fields}`` and :func:`decode` turns a
payload back into ``(t, command)`` or raises :class:`CommandError` naming the field and the
rule. Whatever :func:`decode` returns is finite, in range and sized, so the FCC never
re-checks it.

===============  =================================================================
kind             fields
===============  =================================================================
``heartbeat``    -- (the GCS is alive; sent at 10 Hz of sim time)
``arm``          --
``disarm``       --
``takeoff``      ``altitude`` [m above home, 0.2-10]
``goto``         ``position`` [NED m, 3 finite numbers], ``yaw`` [rad]
``hold``         --
``land``         --
``table``        ``t_ilc`` [s], ``U`` [(N, 2|3) NED m], ``start`` [sim s],
                 ``interpolation`` (zoh | linear), ``hold_down`` [m], ``yaw`` [rad],
                 ``iteration`` (the trial j; -1: not a learning trial)
``controller``   ``name`` (the FCC's position controller: px4, l1, mrac, mrac-hedging)
===============  =================================================================
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from learnfly.intake import Drops
from learnfly.messages import WINDOW, decode_json, encode_json
from learnfly.messages import receive as receive_message
from learnfly.payloads import PayloadError

MAX_POSITION = 1.0e4  # m: anything farther is garbage, not a position
MAX_YAW = 4.0 * math.pi  # rad
MAX_TABLE_ROWS = 100_000  # 83 min at 0.05 s
MAX_ITERATION = 100_000
ARENA_MARGIN = 0.2  # m: goto and table points stay this far inside the arena (braking room)


class CommandError(ValueError):
    """A command that cannot be decoded or breaks a rule (the message says which)."""


def _number(name: str, value: Any, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise CommandError(f"{name} = {value!r}, must be a number")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float range
        v = math.inf
    if not math.isfinite(v) or not lo <= v <= hi:
        raise CommandError(f"{name} = {value!r}, must be a finite number in [{lo:g}, {hi:g}]")
    return v


def _integer(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        if not (isinstance(value, float) and value.is_integer()):
            raise CommandError(f"{name} = {value!r}, must be an integer")
    v = _number(name, value, lo, hi)
    return int(v)


def _bare(kind: str, doc: str) -> type:
    """A command without fields (frozen dataclass whose class attribute ``kind`` names it)."""
    cls = dataclass(frozen=True)(type(kind.capitalize(), (), {"kind": kind, "__doc__": doc}))
    cls.__module__ = __name__
    return cls


Heartbeat = _bare("heartbeat", "The GCS is alive (sent at 10 Hz of sim time).")
Arm = _bare("arm", "Arm the vehicle (PX4 pre-arm checks apply).")
Disarm = _bare("disarm", "Disarm the vehicle.")
Hold = _bare("hold", "Hold the current position (offboard position set-points).")
Land = _bare("land", "Land where the vehicle is (PX4 AUTO.LAND).")


@dataclass(frozen=True)
class Takeoff:
    altitude: float = 2.0
    kind: ClassVar[str] = "takeoff"

    def __post_init__(self) -> None:
        object.__setattr__(self, "altitude", _number("altitude", self.altitude, 0.2, 10.0))


@dataclass(frozen=True)
class Goto:
    position: tuple[float, float, float]
    yaw: float = 0.0
    kind: ClassVar[str] = "goto"

    def __post_init__(self) -> None:
        p = self.position
        if isinstance(p, str | bytes) or not hasattr(p, "__len__") or len(p) != 3:
            raise CommandError(f"position = {p!r}, must be 3 NED numbers [m]")
        pos = tuple(_number(f"position[{i}]", v, -MAX_POSITION, MAX_POSITION)
                    for i, v in enumerate(p))
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "yaw", _number("yaw", self.yaw, -MAX_YAW, MAX_YAW))


@dataclass(frozen=True)
class Table:
    """A set-point table U_j (thesis §9.4): ``U[k]`` applied from ``start + k t_ilc``."""

    t_ilc: float
    U: np.ndarray
    start: float
    interpolation: str = "zoh"
    hold_down: float = -2.0
    yaw: float = 0.0
    iteration: int = 0
    kind: ClassVar[str] = "table"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "t_ilc", _number("t_ilc", self.t_ilc, 1e-3, 1.0))
        set_(self, "start", _number("start", self.start, -1e9, 1e9))
        set_(self, "hold_down", _number("hold_down", self.hold_down, -100.0, 0.0))
        set_(self, "yaw", _number("yaw", self.yaw, -MAX_YAW, MAX_YAW))
        set_(self, "iteration", _integer("iteration", self.iteration, -1, MAX_ITERATION))
        if self.interpolation not in ("zoh", "linear"):
            raise CommandError(f"interpolation = {self.interpolation!r}, must be zoh or linear")
        try:
            U = np.array(self.U, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise CommandError(f"U is not a table of numbers: {exc}") from exc
        if U.ndim != 2 or U.shape[1] not in (2, 3) or not 1 <= U.shape[0] <= MAX_TABLE_ROWS:
            raise CommandError(f"U has shape {U.shape}, must be (N, 2) or (N, 3) with "
                               f"1 <= N <= {MAX_TABLE_ROWS}")
        if not np.all(np.isfinite(U)) or np.any(np.abs(U) > MAX_POSITION):
            raise CommandError(f"U has non-finite values or values beyond {MAX_POSITION:g} m")
        U.setflags(write=False)
        set_(self, "U", U)


@dataclass(frozen=True)
class SelectController:
    name: str = "px4"
    kind: ClassVar[str] = "controller"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not 0 < len(self.name) <= 32:
            raise CommandError(f"name = {self.name!r}, must be a controller name")


Command = Heartbeat | Arm | Disarm | Hold | Land | Takeoff | Goto | Table | SelectController
KINDS: dict[str, type] = {c.kind: c for c in (Heartbeat, Arm, Disarm, Hold, Land, Takeoff,
                                              Goto, Table, SelectController)}


def to_dict(cmd: Command) -> dict[str, Any]:
    """The wire fields of a command (``cmd`` = its kind)."""
    out: dict[str, Any] = {"cmd": cmd.kind}
    for f in fields(cmd):
        v = getattr(cmd, f.name)
        out[f.name] = v.tolist() if isinstance(v, np.ndarray) else \
            list(v) if isinstance(v, tuple) else v
    return out


def from_dict(d: Mapping[str, Any]) -> Command:
    """The command a decoded JSON object describes; :class:`CommandError` if none."""
    if not isinstance(d, Mapping):
        raise CommandError(f"a command must be a JSON object, got {type(d).__name__}")
    kind = d.get("cmd")
    cls = KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise CommandError(f"unknown command {kind!r} (known: {', '.join(KINDS)})")
    names = {f.name for f in fields(cls)}
    extra = set(d) - names - {"cmd", "v", "t"}
    if extra:
        raise CommandError(f"command {kind!r}: unknown fields {sorted(map(str, extra))} "
                           f"(known: {', '.join(sorted(names)) or 'none'})")
    try:
        return cls(**{k: d[k] for k in names if k in d})
    except TypeError as exc:  # a required field is missing
        raise CommandError(f"command {kind!r}: {exc}") from exc


def encode(t: float, cmd: Command) -> bytes:
    """A command on the wire, stamped with the sender's sim time ``t``."""
    return encode_json(t, to_dict(cmd))


def decode(raw: bytes) -> tuple[float, Command]:
    """``(t, command)`` of a payload; :class:`CommandError` for anything else."""
    try:
        msg = decode_json(raw)
    except PayloadError as exc:
        raise CommandError(str(exc)) from exc
    t = msg.get("t")
    t = _number("t", t, -1e12, 1e12) if t is not None else math.nan
    return t, from_dict(msg)


def _decode_for_receive(raw: bytes) -> dict[str, Any]:
    try:
        t, cmd = decode(raw)
    except CommandError as exc:
        raise PayloadError(str(exc), reason="command") from exc
    return {"t": t, "command": cmd}


def receive(sample, log: logging.Logger, *, now: Callable[[], float] | float | None = None,
            window: tuple[float, float] | None = None,
            drops: Drops | None = None) -> tuple[float, Command] | None:
    """``(t, command)`` of a Zenoh sample, or None: a bad one is dropped, counted (reason
    ``command``, or those of :func:`learnfly.messages.receive`) and logged rate-limited."""
    m = receive_message(sample, _decode_for_receive, "command", log, now=now,
                        window=WINDOW if window is None else window, drops=drops)
    return None if m is None else (m["t"], m["command"])


__all__ = ["Arm", "Command", "CommandError", "Disarm", "Goto", "Heartbeat", "Hold", "KINDS",
           "Land", "SelectController", "Table", "Takeoff", "decode", "encode", "from_dict",
           "receive", "to_dict"]


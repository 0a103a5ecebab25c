"""Payload encoding of the log writer: strict JSON, finite vectors, Foxglove timestamps and
poses, the three messages of a world-truth sample.

A NaN or an infinity anywhere in a payload raises :class:`NonFiniteError` (the writer
catches it and refuses the message); ``None`` is the JSON ``null`` of "not set".
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from foxglove import messages as fm

from gcs.flightlog.schemas import FRAME_NED


class NonFiniteError(ValueError):
    """A message field is NaN or infinite (caught inside the writer, never raised out)."""


def json_default(o: Any) -> Any:
    """``json.dumps`` hook: numpy arrays and scalars, sets and tuples become lists."""
    if hasattr(o, "tolist"):  # numpy arrays and scalars
        return o.tolist()
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    raise TypeError(f"cannot write {type(o).__name__} to a JSON channel")


def dumps(d: Mapping[str, Any]) -> str:
    """Compact strict JSON of ``d``; raises :class:`NonFiniteError` on NaN / inf."""
    try:
        return json.dumps(d, allow_nan=False, default=json_default, separators=(",", ":"))
    except ValueError as exc:  # json raises ValueError("Out of range float values ...")
        raise NonFiniteError(str(exc)) from exc


def finite(name: str, values: Sequence[float], n: int) -> list[float]:
    """``values`` as ``n`` finite floats; ValueError (wrong length) or NonFiniteError."""
    v = list(map(float, values))
    if len(v) != n:
        raise ValueError(f"{name} has {len(v)} elements, expected {n}")
    if not all(map(math.isfinite, v)):
        raise NonFiniteError(f"{name} = {v}")
    return v


def stamp(t_ns: int) -> fm.Timestamp:
    """Sim time in ns as a Foxglove timestamp (seconds + nanoseconds since sim start)."""
    return fm.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def pose_parts(position: Sequence[float],
               quaternion: Sequence[float]) -> tuple[fm.Vector3, fm.Quaternion]:
    """A finite position and ``[w, x, y, z]`` quaternion as Foxglove messages."""
    p = finite("position", position, 3)
    w, x, y, z = finite("quaternion", quaternion, 4)
    return fm.Vector3(x=p[0], y=p[1], z=p[2]), fm.Quaternion(x=x, y=y, z=z, w=w)


def truth_messages(veh: str, t: float, t_ns: int, position: Sequence[float],
                   quaternion: Sequence[float], velocity: Sequence[float],
                   rates: Sequence[float], flags: int | None,
                   ) -> tuple[fm.PoseInFrame, fm.FrameTransform, str]:
    """The truth pose (frame ``ned``), the ``ned`` -> ``veh`` transform and the twist JSON
    of one world-truth sample (:meth:`gcs.flightlog.FlightLog.log_truth`), built once."""
    p, q = pose_parts(position, quaternion)
    twist = {"t": float(t), "velocity": finite("velocity", velocity, 3),
             "rates": finite("rates", rates, 3), "quaternion": [float(v) for v in quaternion]}
    if flags is not None:
        twist["on_ground"] = bool(int(flags) & 1)
        twist["armed"] = bool(int(flags) & 2)
    s = dumps(twist)
    ts = stamp(t_ns)  # one stamp and one pose for both messages: they copy them
    pose = fm.PoseInFrame(timestamp=ts, frame_id=FRAME_NED,
                          pose=fm.Pose(position=p, orientation=q))
    tf = fm.FrameTransform(timestamp=ts, parent_frame_id=FRAME_NED, child_frame_id=veh,
                           translation=p, rotation=q)
    return pose, tf, s

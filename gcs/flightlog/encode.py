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
    return _vector3(finite("position", position, 3)), \
        _quaternion(finite("quaternion", quaternion, 4))


def _vector3(p: list[float]) -> fm.Vector3:
    return fm.Vector3(x=p[0], y=p[1], z=p[2])


def _quaternion(q: list[float]) -> fm.Quaternion:
    w, x, y, z = q
    return fm.Quaternion(x=x, y=y, z=z, w=w)


_TWIST = '{"t":%r,"velocity":[%r,%r,%r],"rates":[%r,%r,%r],"quaternion":[%r,%r,%r,%r]%s}'
_FLAGS = ('', ',"on_ground":false,"armed":false', ',"on_ground":true,"armed":false',
          ',"on_ground":false,"armed":true', ',"on_ground":true,"armed":true')


def twist_json(t: float, velocity: list[float], rates: list[float], quaternion: list[float],
               flags: int | None) -> str:
    """:func:`dumps` of the truth twist ``{t, velocity, rates, quaternion[, on_ground,
    armed]}`` from finite floats, formatted directly (``%r`` is JSON's float repr): the same
    text in a third of the time."""
    f = 0 if flags is None else 1 + (int(flags) & 3)
    return _TWIST % (t, *velocity, *rates, *quaternion, _FLAGS[f])


def truth_messages(veh: str, t: float, t_ns: int, position: Sequence[float],
                   quaternion: Sequence[float], velocity: Sequence[float],
                   rates: Sequence[float], flags: int | None,
                   ) -> tuple[fm.PoseInFrame, fm.FrameTransform, str]:
    """The truth pose (frame ``ned``), the ``ned`` -> ``veh`` transform and the twist JSON
    of one world-truth sample at a finite ``t`` (:meth:`gcs.flightlog.FlightLog.log_truth`),
    built once; NonFiniteError or ValueError on a bad vector."""
    pos, quat = finite("position", position, 3), finite("quaternion", quaternion, 4)
    s = twist_json(float(t), finite("velocity", velocity, 3), finite("rates", rates, 3), quat,
                   flags)
    p, q, ts = _vector3(pos), _quaternion(quat), stamp(t_ns)  # shared: the messages copy
    pose = fm.PoseInFrame(timestamp=ts, frame_id=FRAME_NED,
                          pose=fm.Pose(position=p, orientation=q))
    tf = fm.FrameTransform(timestamp=ts, parent_frame_id=FRAME_NED, child_frame_id=veh,
                           translation=p, rotation=q)
    return pose, tf, s

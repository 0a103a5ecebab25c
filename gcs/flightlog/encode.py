"""Payload encoding of the log writer: strict JSON, finite vectors, Foxglove timestamps.

A NaN or an infinity anywhere in a payload raises :class:`NonFiniteError` (the writer
catches it and refuses the message); ``None`` is the JSON ``null`` of "not set".
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from foxglove import messages as fm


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
    v = [float(x) for x in values]
    if len(v) != n:
        raise ValueError(f"{name} has {len(v)} elements, expected {n}")
    if not all(math.isfinite(x) for x in v):
        raise NonFiniteError(f"{name} = {v}")
    return v


def stamp(t_ns: int) -> fm.Timestamp:
    """Sim time in ns as a Foxglove timestamp (seconds + nanoseconds since sim start)."""
    return fm.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)

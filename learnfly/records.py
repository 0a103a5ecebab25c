"""Typed log records shared by the FCC, the MCAP writer, ``gcs learn`` and ``gcs review``.

* :class:`SetpointRecord` -- one set-point the FCC sent (``learnfly/fcc/<veh>/setpoint`` on
  Zenoh, ``/fcc/<veh>/setpoint`` in the MCAP): the applied U_j, not the intended one.
* :class:`IterationRecord` -- the ``/iteration`` marker of a trial; at ``phase = "stop"`` it
  holds everything needed to redo the offline update from the log alone (the lifted model,
  the learner parameters, U_j, Y_j, Y_d, and the U_{j+1} that was flown next).

Index names follow the thesis: ``j`` is the trial (iteration), ``k`` the sample of the
set-point table (-1 where none applies). :meth:`from_dict` validates what a log or a peer
gives (types, shapes, finiteness) and raises :class:`RecordError` naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from learnfly.messages import plain

MAX_SAMPLES = 100_000


class RecordError(ValueError):
    """A record whose fields are missing, mistyped, mis-sized or not finite."""


def _num(d: Mapping[str, Any], key: str, default: Any = ..., finite: bool = True) -> float:
    v = d.get(key, default)
    if v is ...:
        raise RecordError(f"field {key!r} is missing")
    if v is None and default is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise RecordError(f"field {key!r} = {v!r:.40}, must be a number")
    if finite and not math.isfinite(v):
        raise RecordError(f"field {key!r} = {v}, must be finite")
    return float(v)


def _int(d: Mapping[str, Any], key: str, default: Any = ...) -> int:
    v = d.get(key, default)
    if v is ...:
        raise RecordError(f"field {key!r} is missing")
    if isinstance(v, bool) or not isinstance(v, int) or abs(v) > 10**9:
        raise RecordError(f"field {key!r} = {v!r:.40}, must be an integer")
    return int(v)


def _array(d: Mapping[str, Any], key: str, table: bool = True) -> np.ndarray:
    """A finite array: a table (N, 2) with 1 <= N <= MAX_SAMPLES, or any non-empty array."""
    if key not in d:
        raise RecordError(f"field {key!r} is missing")
    try:
        a = np.array(d[key], dtype=float)
    except (TypeError, ValueError) as exc:
        raise RecordError(f"field {key!r} is not an array of numbers") from exc
    if table and (a.ndim != 2 or a.shape[1] != 2 or not 0 < a.shape[0] <= MAX_SAMPLES):
        raise RecordError(f"field {key!r} has shape {a.shape}, must be (N, 2) with "
                          f"1 <= N <= {MAX_SAMPLES}")
    if a.size == 0 or a.size > 16 * MAX_SAMPLES or not np.all(np.isfinite(a)):
        raise RecordError(f"field {key!r} must be a non-empty array of finite numbers")
    return a


@dataclass(frozen=True)
class SetpointRecord:
    """A position set-point as the FCC sent it, at sim time ``t``."""

    t: float  # s, sim time it was sent
    j: int  # trial index of its table (-1: not a table)
    k: int  # sample of the table (-1: before the table, or none)
    position: tuple[float, float, float]  # m, NED

    def to_dict(self) -> dict[str, Any]:
        return {"t": self.t, "j": self.j, "k": self.k, "position": list(self.position)}

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> SetpointRecord:
        if not isinstance(d, Mapping):
            raise RecordError("a set-point record must be an object")
        p = d.get("position")
        if not isinstance(p, list | tuple) or len(p) != 3:
            raise RecordError(f"field 'position' = {p!r:.60}, must be 3 numbers")
        pos = tuple(_num({"p": v}, "p") for v in p)
        return SetpointRecord(_num(d, "t"), _int(d, "j", -1), _int(d, "k", -1),
                              pos)  # type: ignore[arg-type]


@dataclass(frozen=True)
class IterationRecord:
    """The ``/iteration`` record of trial ``j`` (``phase`` start or stop)."""

    t: float
    j: int
    phase: str  # "start" | "stop"
    # at "stop": what the update used and produced (principle: the log is the experiment)
    mission: str = ""
    algorithm: str = ""
    t_ilc: float = math.nan
    shift: int = 0
    delay_steps: int = 0
    markov: np.ndarray | None = None  # the lifted model's Markov parameters
    params: Mapping[str, Any] = field(default_factory=dict)
    t_start: float = math.nan
    U_j: np.ndarray | None = None  # (N, 2) applied set-points, m NED
    Y_j: np.ndarray | None = None  # (N, 2) measured at the output times, m NED
    Y_d: np.ndarray | None = None  # (N, 2) reference, m NED
    e_pos: float = math.nan  # eq. (9.11), m
    U_next: np.ndarray | None = None  # (N, 2) the table flown at trial j + 1
    update_seconds: float = math.nan
    last: bool = False
    tags: Mapping[str, Any] = field(default_factory=dict)  # case, vehicle, controller, ...

    LEARNING = ("mission", "algorithm", "t_ilc", "shift", "delay_steps", "markov", "params",
                "t_start", "U_j", "Y_j", "Y_d", "e_pos", "U_next", "update_seconds", "last")

    @property
    def has_learning(self) -> bool:
        return self.phase == "stop" and self.U_j is not None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"t": self.t, "j": self.j, "phase": self.phase, **self.tags}
        if self.has_learning:
            for k in self.LEARNING:
                v = getattr(self, k)
                if isinstance(v, float) and math.isnan(v):
                    v = None
                out[k] = dict(v) if isinstance(v, Mapping) else plain(v)
        return out

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> IterationRecord:
        if not isinstance(d, Mapping):
            raise RecordError("an iteration record must be an object")
        phase = d.get("phase")
        if phase not in ("start", "stop"):
            raise RecordError(f"field 'phase' = {phase!r:.40}, must be 'start' or 'stop'")
        known = {"t", "j", "phase", *IterationRecord.LEARNING}
        tags = {k: v for k, v in d.items() if k not in known}
        for k, v in tags.items():
            if not isinstance(k, str) or len(k) > 64 or not (
                    v is None or isinstance(v, bool | int | float)
                    or isinstance(v, str) and len(v) <= 256):
                raise RecordError(f"tag {str(k)[:40]!r} = {v!r:.40}: a tag must be a name "
                                  "with a number, a text (<= 256) or null")
        j = _int(d, "j")
        if not 0 <= j <= 100_000:
            raise RecordError(f"field 'j' = {j}, must be a trial index in [0, 100000]")
        base = dict(t=_num(d, "t"), j=j, phase=phase, tags=tags)
        if phase != "stop" or "U_j" not in d:
            return IterationRecord(**base)
        params = d.get("params", {})
        if not isinstance(params, Mapping) or len(params) > 64 or not all(
                isinstance(k, str) and (v is None or isinstance(v, str) and len(v) <= 64 or
                                        isinstance(v, int | float) and not isinstance(v, bool)
                                        and math.isfinite(v)) for k, v in params.items()):
            raise RecordError("field 'params' must be an object of names with finite numbers, "
                              "short texts or null")
        markov = _array(d, "markov", table=False)
        if markov.ndim not in (1, 2) or markov.shape[-1] > MAX_SAMPLES:
            raise RecordError(f"field 'markov' has shape {markov.shape}, must be (n,) or "
                              f"(axes, n) with n <= {MAX_SAMPLES}")
        U_j, Y_j, Y_d = (_array(d, k) for k in ("U_j", "Y_j", "Y_d"))
        if not U_j.shape == Y_j.shape == Y_d.shape:
            raise RecordError(f"U_j {U_j.shape}, Y_j {Y_j.shape} and Y_d {Y_d.shape} must "
                              "have one shape")
        algorithm = d.get("algorithm")
        if not isinstance(algorithm, str) or not 0 < len(algorithm) <= 32:
            raise RecordError(f"field 'algorithm' = {algorithm!r:.40}, must be a name")
        U_next = _array(d, "U_next")
        if U_next.shape != U_j.shape:
            raise RecordError(f"field 'U_next' has shape {U_next.shape}, U_j {U_j.shape}")
        t_ilc = _num(d, "t_ilc")
        if not 1e-3 <= t_ilc <= 1.0:
            raise RecordError(f"field 't_ilc' = {t_ilc:g}, must be in [0.001, 1] s")
        shift, delay_steps = _int(d, "shift", 0), _int(d, "delay_steps", 0)
        if not (0 <= shift <= 1000 and 0 <= delay_steps <= 1000):
            raise RecordError(f"fields 'shift' = {shift}, 'delay_steps' = {delay_steps}, "
                              "must be in [0, 1000]")
        e_pos = _num(d, "e_pos", None)
        if e_pos < 0:
            raise RecordError(f"field 'e_pos' = {e_pos:g}, must be >= 0")
        mission, last = d.get("mission", ""), d.get("last", False)
        if not isinstance(mission, str) or len(mission) > 256 or not isinstance(last, bool):
            raise RecordError(f"field 'mission' = {mission!r:.40} must be a text, 'last' = "
                              f"{last!r:.20} true or false")
        return IterationRecord(
            **base, mission=mission, algorithm=algorithm, t_ilc=t_ilc, shift=shift,
            delay_steps=delay_steps, markov=markov, params=dict(params),
            t_start=_num(d, "t_start", None), U_j=U_j, Y_j=Y_j, Y_d=Y_d, e_pos=e_pos,
            U_next=U_next, update_seconds=_num(d, "update_seconds", None), last=last)


__all__ = ["IterationRecord", "RecordError", "SetpointRecord"]

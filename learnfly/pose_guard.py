"""Spoofing detection on one body's mocap stream (issue 15, item 3), for the FCC (which stops
forwarding the body's poses to the FCU) and the GCS (which never logs foreign frames as
mocap).

The mocap process stamps each pose with Zenoh source info (its publisher's global id and a
sequence number). A stream is *consistent* while every frame comes from the one established
source, with increasing sequence numbers and capture times, and moves no faster than the
vehicle can: ``|p_k - p_{k-1}| <= max_speed (t_k - t_{k-1}) + margin``. A frame that breaks
one of these (a second publisher, a forged id whose sequence collides, a rewind, a jump) is
flagged; no frame is passed on until the stream has been consistent again for ``recover``
seconds of capture time (and none in the first ``warmup`` s of a stream, so that a single
absurd first frame cannot pass; a later honest frame flags it as a rewind or a jump). The
FCU coasts meanwhile and fails safe as for a dropout. Frames of a foreign source are never
passed on. The established source may change only after it has been silent for ``recover``
of the receiver's time (a restarted mocap process), and that change is flagged too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

REASONS = ("source", "sequence", "rewind", "jump")
Source = tuple[str, int] | None  # (zenoh id, entity id) of the publisher, None if not given


def source_of(sample) -> tuple[Source, int | None]:
    """``((zid, eid), sequence number)`` of a Zenoh sample, ``(None, None)`` without source
    info; never raises."""
    try:
        info = sample.source_info
        if info is None:
            return None, None
        return (str(info.source_id.zid), int(info.source_id.eid)), int(info.source_sn)
    except Exception:  # noqa: BLE001 - a sample without (or with odd) source info
        return None, None


@dataclass
class PoseGuard:
    """One body's stream check (see the module docstring); :meth:`check` says whether a
    frame may be used."""

    body: str
    max_speed: float = 15.0  # m/s: faster than any arena vehicle flies
    margin: float = 0.05  # m: mocap noise and a lost frame or two
    recover: float = 0.5  # s of capture time of consistent frames before passing on again
    warmup: float = 0.0  # s of capture time at the start of a stream that pass nothing
    strict: bool = True  # False (the GCS): a suspect stream's unflagged frames still pass
    source: Source = None
    established: bool = False
    flags: dict[str, int] = field(default_factory=dict)
    suspect: bool = False
    last_reason: str = ""
    _sn: int | None = None
    _t: float = -math.inf  # capture time of the newest frame of the source
    _p: tuple[float, float, float] | None = None  # position of the newest valid frame
    _tp: float = -math.inf  # its capture time
    _clear_at: float = -math.inf  # capture time from which frames pass again
    _warm_until: float = -math.inf
    _seen: float = -math.inf  # receiver time of the newest frame of the source

    def check(self, capture_time: float, position: Sequence[float], valid: bool,
              source: Source = None, sn: int | None = None,
              now: float | None = None) -> tuple[bool, str | None]:
        """``(use it, what was flagged or None)`` for one decoded frame; ``now`` is the
        receiver's sim time (the silence of the source is judged on it, never on a stamp
        the newcomer chose; the capture time when not given)."""
        now = capture_time if now is None or not math.isfinite(now) else now
        if not self.established:  # the first frame: nothing passes for `warmup` s
            self.source, self.established = source, True
            self._clear_at = self._warm_until = capture_time + self.warmup
        elif source != self.source:
            if now - self._seen > self.recover:  # the old source fell silent: adopt
                old, self.source, self._sn = self.source, source, None
                self._t, self._p, self._seen = -math.inf, None, now
                return self._flag(capture_time, "source",
                                  f"new mocap source {source} after {old} fell silent")
            return self._flag(None, "source", f"a second publisher {source} on {self.body}'s "
                                              f"pose (the source is {self.source})")
        why = None
        if sn is not None and self._sn is not None and sn <= self._sn:
            why = ("sequence", f"sequence number {sn} after {self._sn}")
        elif capture_time <= self._t:
            why = ("rewind", f"capture time {capture_time:.4f} s after {self._t:.4f} s")
        elif valid and self._p is not None:
            d = math.dist(position, self._p)
            allowed = self.max_speed * (capture_time - self._tp) + self.margin
            if d > allowed:
                why = ("jump", f"moved {d:.3f} m in {capture_time - self._tp:.4f} s "
                               f"(at most {allowed:.3f} m)")
        # the reference is always the newest frame of the source: one outlier is one flag,
        # and the honest stream that follows it is consistent again after `recover`
        self._sn, self._t, self._seen = sn, capture_time, now
        if valid:
            self._p, self._tp = tuple(float(v) for v in position), capture_time
        if why is not None:
            return self._flag(capture_time, *why)
        if self.suspect and capture_time >= self._clear_at:
            self.suspect = False
        if not self.strict:
            return capture_time >= self._warm_until, None
        return not self.suspect and capture_time >= self._clear_at, None

    def _flag(self, capture_time: float | None, reason: str, detail: str) -> tuple[bool, str]:
        self.flags[reason] = self.flags.get(reason, 0) + 1
        self.last_reason = detail
        self.suspect = True
        if capture_time is not None:
            self._clear_at = capture_time + self.recover
        else:
            self._clear_at = max(self._clear_at, self._t + self.recover)
        return False, reason

    def status(self) -> dict:
        """For the process status (JSON-ready)."""
        return {"suspect": self.suspect, "flags": dict(sorted(self.flags.items())),
                "last": self.last_reason}


__all__ = ["REASONS", "PoseGuard", "source_of"]

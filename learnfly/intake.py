"""Dropped input: counted per key and reason, logged at most once per key and reason per
second (issue 15: a 5,000-frame flood of bad frames is a handful of log lines, not 5,000).

:func:`learnfly.messages.receive` reports every message it drops to a :class:`Drops` (the
process-wide :data:`DROPS` unless given another); a process puts :meth:`Drops.snapshot`
on its status so that the GCS and the MCAP see what was refused.

Reasons: ``size`` (payload too large), ``decode`` (not a known schema or not JSON),
``range`` (a number non-finite or outside its physical range), ``fields`` (unknown or
missing fields), ``future`` / ``past`` (time stamp outside the receiver's window),
``command`` (a typed command that breaks a rule of :mod:`learnfly.commands`), ``sender``
(a command without the arena GCS's MAC, or a replay: :mod:`learnfly.command_auth`), ``spoof``
(a mocap frame :class:`learnfly.pose_guard.PoseGuard` flagged, or one of a stream not yet
consistent again), ``error`` (anything else a decoder raised).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

REASONS = ("size", "decode", "range", "fields", "future", "past", "command", "sender", "spoof",
           "error")


class Drops:
    """Drop counts per ``(key, reason)`` with a rate-limited log.

    Parameters
    ----------
    period : s of ``clock`` between two log lines of one key and reason.
    clock : monotonic seconds (wall time by default; a test passes its own).
    """

    def __init__(self, period: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self.period = period
        self.clock = clock
        self.counts: dict[tuple[str, str], int] = {}
        self._logged: dict[tuple[str, str], tuple[float, int]] = {}  # (when, count then)
        self._lock = threading.Lock()

    def drop(self, key: str, reason: str, detail: str, log: logging.Logger | None) -> None:
        """Count one dropped message; log it if this key and reason were quiet for a period."""
        k = (key, reason)
        now = self.clock()
        with self._lock:
            n = self.counts[k] = self.counts.get(k, 0) + 1
            when, before = self._logged.get(k, (-float("inf"), 0))
            due = now - when >= self.period
            if due:
                self._logged[k] = (now, n)
        if due and log is not None:
            log.warning("dropped %d %s message(s) on %s (%d in all): %s", n - before, reason,
                        key, n, detail[:200])

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self.counts.values())

    def snapshot(self) -> dict[str, dict[str, int]]:
        """``{key: {reason: count}}``, JSON-ready (for the process status)."""
        out: dict[str, dict[str, int]] = {}
        with self._lock:
            for (key, reason), n in sorted(self.counts.items()):
                out.setdefault(key, {})[reason] = n
        return out


DROPS = Drops()  # the process-wide counts (one process, one arena role)

__all__ = ["DROPS", "REASONS", "Drops"]

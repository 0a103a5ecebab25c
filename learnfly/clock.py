"""Sim time seen from a process that does not own it (the FCC, the GCS).

The FCU simulator owns sim time and stamps every message with it; a client keeps the
newest stamp and extrapolates with ``speed`` x the wall time since it arrived, for at most
``max_extrapolation`` wall seconds (if the stamps stop, the simulation has stopped, and so
does its time). ``now()`` never goes backwards.

No single first stamp sets the clock (issue 15): with ``confirm`` = n > 1 the clock starts
only when n of the recent stamps agree (each pair's sim-time difference within
``tolerance`` of ``speed`` x their wall-time difference), so one absurd first frame (a
far-future stamp that would make every honest stamp look "past" for good) is outvoted;
after the start, :func:`learnfly.messages.receive` keeps such stamps out of the clock.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque


class SimClock:
    def __init__(self, speed: float, max_extrapolation: float = 0.05, confirm: int = 1,
                 tolerance: float = 1.0):
        self.speed = speed
        self.max_extrapolation = max_extrapolation
        self.confirm = max(1, int(confirm))
        self.tolerance = tolerance  # s of sim time
        self._candidates: deque[tuple[float, float]] = deque(maxlen=4 * self.confirm)
        self._stamp = -math.inf
        self._wall = 0.0
        self._last = -math.inf
        self._lock = threading.Lock()

    def observe(self, t_stamp: float) -> None:
        """A message stamped ``t_stamp`` arrived now (older stamps are ignored)."""
        wall = time.monotonic()
        with self._lock:
            if self._stamp == -math.inf and self.confirm > 1:
                self._candidates.append((t_stamp, wall))
                agree = [t for t, w in self._candidates if abs((t_stamp - t) - self.speed *
                                                              (wall - w)) <= self.tolerance]
                if len(agree) < self.confirm:
                    return
                t_stamp = max(agree)
                self._candidates.clear()
            if t_stamp > self._stamp:
                self._stamp, self._wall = t_stamp, wall

    def now(self) -> float:
        """Current sim time (-inf before the first message)."""
        with self._lock:
            if self._stamp == -math.inf:
                return -math.inf
            dt = min(time.monotonic() - self._wall, self.max_extrapolation)
            self._last = max(self._last, self._stamp + dt * self.speed)
            return self._last

    def window_refs(self) -> tuple[float, float]:
        """``(newest stamp, horizon)``: what a receiver judges a new stamp against (not
        older than the newest by much, not beyond the horizon), for
        :func:`learnfly.messages.receive`."""
        with self._lock:
            if self._stamp == -math.inf:
                return -math.inf, -math.inf
            return self._stamp, self._stamp + (time.monotonic() - self._wall) * self.speed

    def silent_for(self) -> float:
        """Wall seconds since the newest stamp arrived (0 before the first one)."""
        with self._lock:
            return 0.0 if self._stamp == -math.inf else time.monotonic() - self._wall

    @property
    def started(self) -> bool:
        return self._stamp > -math.inf

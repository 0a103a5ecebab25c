"""Sim time seen from a process that does not own it (the FCC, the GCS).

The FCU simulator owns sim time and stamps every message with it; a client keeps the
newest stamp and extrapolates with ``speed`` x the wall time since it arrived, for at most
``max_extrapolation`` wall seconds (if the stamps stop, the simulation has stopped, and so
does its time). ``now()`` never goes backwards.
"""

from __future__ import annotations

import math
import threading
import time


class SimClock:
    def __init__(self, speed: float, max_extrapolation: float = 0.05):
        self.speed = speed
        self.max_extrapolation = max_extrapolation
        self._stamp = -math.inf
        self._wall = 0.0
        self._last = -math.inf
        self._lock = threading.Lock()

    def observe(self, t_stamp: float) -> None:
        """A message stamped ``t_stamp`` arrived now (older stamps are ignored)."""
        with self._lock:
            if t_stamp > self._stamp:
                self._stamp, self._wall = t_stamp, time.monotonic()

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

"""Sim time seen from a process that does not own it (the FCC, the GCS).

The FCU simulator owns sim time and stamps every message with it; a client keeps the
newest stamp and extrapolates with ``speed`` x the wall time since it arrived.
"""

from __future__ import annotations

import math
import threading
import time


class SimClock:
    def __init__(self, speed: float):
        self.speed = speed
        self._t = -math.inf
        self._wall = 0.0
        self._lock = threading.Lock()

    def observe(self, t_stamp: float) -> None:
        """A message stamped ``t_stamp`` arrived now (older stamps never pull time back)."""
        with self._lock:
            now = time.monotonic()
            if self._t == -math.inf or t_stamp > self._t + (now - self._wall) * self.speed - 1e-3:
                self._t, self._wall = t_stamp, now

    def now(self) -> float:
        """Current sim time (-inf before the first message)."""
        with self._lock:
            if self._t == -math.inf:
                return -math.inf
            return self._t + (time.monotonic() - self._wall) * self.speed

    @property
    def started(self) -> bool:
        return self._t > -math.inf

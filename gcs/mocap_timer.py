"""Free-running ``gcs mocap``: each frame goes out when its camera latency has elapsed
(issue 14, item 5), not at the next truth sample.

The truth arrives every 4 ms of sim time (fcu-sim's I/O tick); publishing a frame at the
first truth stamp past ``capture + latency`` added up to 4 ms to the camera model. Here a
thread waits until the sim time of the frame's vehicle reaches ``capture + latency`` and
publishes it then. That sim time is :class:`TruthClock`'s estimate from the truth stamps;
a frame is never captured before the truth at its capture instant has arrived (the pose is
interpolated from it, as before), so a late truth stream delays frames instead of
inventing them. Each truth sample still publishes what its stamp says is due (the old
rule), so nothing waits on the estimate. Lockstep mode does not use this module.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable

MIN_SAMPLES = 16  # truth samples before the clock is trusted (64 ms of sim time)
MAX_WAIT = 0.05  # s of wall between two looks when nothing is due


class TruthClock:
    """Sim time of one fcu-sim seen through its truth stamps: the speed over the last
    ``window`` samples (about 1 s at 250 Hz), the offset from the least-delayed of the last
    ``recent`` (a stamp arrives after its instant, never before, so the largest
    ``t_i + speed (wall - wall_i)`` is the best lower estimate)."""

    def __init__(self, window: int = 256, recent: int = 8):
        self.samples: deque[tuple[float, float]] = deque(maxlen=window)
        self.recent = recent

    def observe(self, t: float, wall: float) -> None:
        if not self.samples or t > self.samples[-1][0]:
            self.samples.append((t, wall))

    @property
    def newest(self) -> float:
        return self.samples[-1][0] if self.samples else -math.inf

    def speed(self) -> float | None:
        """Sim s per wall s (None until :data:`MIN_SAMPLES` spanning some wall time)."""
        if len(self.samples) < MIN_SAMPLES:
            return None
        (t0, w0), (t1, w1) = self.samples[0], self.samples[-1]
        if w1 - w0 < 1e-3 or t1 <= t0:
            return None
        return (t1 - t0) / (w1 - w0)

    def now(self, wall: float) -> float | None:
        """The sim time at ``wall`` (None while :meth:`speed` is)."""
        s = self.speed()
        if s is None:
            return None
        n = len(self.samples)
        return max(self.samples[i][0] + s * (wall - self.samples[i][1])
                   for i in range(max(0, n - self.recent), n))

    def wall_at(self, t: float) -> float | None:
        """The wall time at which sim time reaches ``t`` (None while :meth:`speed` is)."""
        s = self.speed()
        if s is None:
            return None
        n = len(self.samples)
        return min(self.samples[i][1] + (t - self.samples[i][0]) / s
                   for i in range(max(0, n - self.recent), n))


class CameraTimer:
    """One thread for every tracked body: ``add(body, period, latency, publish)``, then
    ``on_truth`` from the truth callbacks; ``publish(t)`` sends the body's frames due by
    sim time ``t`` (:meth:`gcs.mocap.MocapEmulator.poll`), called in order under one lock."""

    def __init__(self):
        self._bodies: dict[str, _Body] = {}
        self._order = threading.Lock()
        self._stop = threading.Event()
        self._wake = threading.Event()  # a starved body's truth arrived, or closing
        self._thread = threading.Thread(target=self._run, name="mocap-camera", daemon=True)
        self.timed = 0  # polls made by the timer (not by a truth sample)

    def add(self, body: str, period: float, latency: float,
            publish: Callable[[float], None]) -> None:
        self._bodies[body] = _Body(period, latency, publish)

    def start(self) -> CameraTimer:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(1.0)

    def on_truth(self, body: str, t: float) -> None:
        """A truth sample of ``body`` stamped ``t`` arrived: publish what it says is due."""
        b = self._bodies[body]
        with self._order:
            b.clock.observe(t, time.monotonic())
            b.poll(t)
            if b.starved:  # the timer waits for this truth
                b.starved = False
                self._wake.set()

    def _run(self) -> None:
        while not self._stop.is_set():
            self._wake.clear()
            wake = time.monotonic() + MAX_WAIT
            for b in list(self._bodies.values()):
                with self._order:
                    due, now = b.due(), b.clock.now(time.monotonic())
                    if now is None:
                        continue
                    if now >= due - 1e-12:
                        if b.clock.newest + b.latency < due - 1e-12:
                            b.starved = True  # no truth at the capture instant yet
                            continue
                        # frames are captured only where the truth has arrived
                        b.poll(min(now, b.clock.newest + b.latency))
                        self.timed += 1
                        due = b.due()
                    wake = min(wake, b.clock.wall_at(due))
            self._wake.wait(max(0.0, wake - time.monotonic()))


class _Body:
    def __init__(self, period: float, latency: float, publish: Callable[[float], None]):
        self.period, self.latency, self.publish = period, latency, publish
        self.clock = TruthClock()
        self.polled = -math.inf  # the newest sim time its frames were published up to
        self.starved = False  # a frame is due but the truth at its capture has not arrived

    def due(self) -> float:
        """Sim time at which the next frame not yet published is due (capture + latency)."""
        if self.polled == -math.inf:
            return self.latency
        k = math.floor((self.polled - self.latency) / self.period + 1e-9) + 1
        return max(0, k) * self.period + self.latency

    def poll(self, t: float) -> bool:
        if t <= self.polled:
            return False
        self.publish(t)
        self.polled = t
        return True

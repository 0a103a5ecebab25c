"""fcu-sim's side of the arena's lockstep (:mod:`learnfly.lockstep`, docs/contracts.md).

:class:`LockstepClock` replaces the real-time pacing of :class:`fcu_sim.process.
FcuSimProcess`: physics runs only up to the horizon the GCS grants, and the 4 ms I/O task
ends each tick with a tick marker to the FCC and waits for the FCC's done marker, handling
what the FCC sent at that tick. A GCS whose grants stop for :data:`SILENT_WALL` s of wall
time, or an FCC that does not answer a tick for as long, is named in one line and left out
(``released``): the simulation then runs free at ``--speed`` and the failsafes act.
"""

from __future__ import annotations

import logging
import select
import threading
import time

from pymavlink.dialects.v20 import common as mav

from learnfly import lockstep as ls
from learnfly.messages import receive

log = logging.getLogger("fcu-sim")


class LockstepClock:
    """Grants in (Zenoh), reached marks out, the FCC's tick exchange on the API link."""

    def __init__(self, session, vehicle: str, link, handle, stopping=lambda: False):
        self.link = link  # the UdpLink the FCC is on (api, or onboard under gcs up)
        self.handle = handle  # handle(msg, link_name, t) -> None: the endpoint's input
        self.stopping = stopping  # () -> bool: the process is shutting down
        self.grant: ls.Grant | None = None
        self.grant_wall = time.monotonic()
        self.gcs_released = False  # the GCS is gone (or released the arena): run free
        self.fcc_released = False  # the FCC is gone: ticks no longer wait for it
        self.ticks = 0
        self.wait_wall = 0.0  # wall s spent waiting for the FCC
        self._cond = threading.Condition()
        self._pub = session.declare_publisher(ls.fcu_key(vehicle))
        self._sub = session.declare_subscriber(ls.GRANT_KEY, self._on_grant)

    def _on_grant(self, sample) -> None:
        m = receive(sample, lambda raw: {"g": ls.Grant.decode(raw)}, "lockstep grant", log)
        if m is None:
            return
        g = m["g"]
        with self._cond:
            self.grant_wall = time.monotonic()
            if self.grant is None or g.seq >= self.grant.seq:
                self.grant = g
            self._cond.notify_all()

    # ---- the horizon ------------------------------------------------------------------
    def announce(self, t: float, **counts: int) -> None:
        """fcu-sim is at ``t`` (reached the horizon, or ready before the first grant), with
        the counts of its truth and telemetry messages."""
        self._pub.put(ls.encode_mark(t, **counts))

    def horizon(self, t: float, timeout: float = 0.25) -> float | None:
        """The granted horizon once it is beyond ``t`` (None: not yet, after ``timeout`` wall
        s; inf: released)."""
        with self._cond:
            end = time.monotonic() + timeout
            while not self.gcs_released:
                g = self.grant
                if g is not None and g.release:
                    self._release_gcs("the GCS released the arena")
                    break
                if g is not None and g.t > t + 1e-9:
                    return g.t
                if self.grant is not None and \
                        time.monotonic() - self.grant_wall > ls.SILENT_WALL:
                    self._release_gcs(f"no grant from the GCS for {ls.SILENT_WALL:g} s of "
                                      "wall time")
                    break
                left = end - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
        return float("inf")

    def _release_gcs(self, why: str) -> None:
        self.gcs_released = True
        log.warning("lockstep: %s: running free from here on", why)

    # ---- the tick exchange (inside the I/O task) ----------------------------------------
    def exchange(self, t: float, boot_ms: int) -> None:
        """Send the tick marker and handle the FCC's messages until its done marker."""
        if self.fcc_released:
            return
        k = ls.io_tick(t)
        self.link.send(mav.MAVLink_named_value_int_message(boot_ms, ls.TICK_NAME.encode(), k))
        self.ticks += 1
        w0 = time.monotonic()
        deadline = w0 + ls.SILENT_WALL
        while True:
            left = deadline - time.monotonic()
            if self.stopping() or (self.grant is not None and self.grant.release):
                self.fcc_released = True  # shutting down, or the GCS released the arena
                break
            if left <= 0:
                self.fcc_released = True
                log.warning("lockstep: the fcc did not answer tick %d (t = %.3f s) within "
                            "%g s of wall time: going on without it", k, t, ls.SILENT_WALL)
                break
            ready, _, _ = select.select([self.link.sock], [], [], min(left, 0.05))
            if not ready:
                continue
            done = False
            for msg in self.link.poll():
                got = ls.marker(msg, ls.DONE_NAME)
                if got is not None:
                    done = done or got == k
                    continue
                self.handle(msg, self.link.name, t)
            if done:
                break
        self.wait_wall += time.monotonic() - w0

    def close(self) -> None:
        self._sub.undeclare()

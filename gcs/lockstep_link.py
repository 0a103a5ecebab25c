"""The GCS's side of the arena's lockstep (:mod:`learnfly.lockstep`, docs/contracts.md).

:class:`LockstepLink` is a :class:`gcs.process.ZenohLink` whose sim time is the horizon the
GCS granted: :meth:`advance` grants ``now + seconds`` (rounded to the vehicle's physics
tick, as :meth:`fcu_sim.harness.Simulation.run` rounds) and returns when fcu-sim reached
it, the FCC finished its last tick before it and the cameras published that tick: every
message of the ticks before the horizon is then in. The grant is repeated every
:data:`learnfly.lockstep.KEEPALIVE_WALL` s of wall time, the GCS's sign of life. A lost
process (the launcher's watch, or no progress for :data:`WAIT_WALL` s) releases the arena
(every process then runs free at ``--speed``) before :class:`ArenaLostError` is raised, so
that the landing that follows works as in a free-running arena.
"""

from __future__ import annotations

import math
import threading
import time

from gcs.process import ArenaLostError, GcsNode, ZenohLink
from learnfly import lockstep as ls
from learnfly.messages import receive
from learnfly.vehicle import load_description

WAIT_WALL = 2 * ls.SILENT_WALL + 5.0  # s of wall without progress: a participant is gone


class LockstepLink(ZenohLink):
    """See the module docstring. ``vehicles`` are (vehicle, body) pairs on one clock."""

    def __init__(self, node: GcsNode, vehicles: list[tuple[str, str]], physics_hz: float,
                 watch=None):
        super().__init__(node, watch=watch)
        self.vehicles = vehicles
        self.dt = 1.0 / physics_hz
        self.t = 0.0
        self.seq = 0
        self.released = False
        self.grant_wall_total = 0.0  # wall s spent in advance()
        self.granted_total = 0.0  # sim s granted
        self._marks: dict[str, float] = {}
        self._counts: dict[str, dict[str, int]] = {}  # key -> the sender's counts
        self.sent: dict[str, int] = {veh: 0 for veh, _ in vehicles}  # commands per vehicle
        self._cond = threading.Condition()
        node.on_receive = self._notify
        s = node._session
        self._pub = s.declare_publisher(ls.GRANT_KEY)
        self._subs = []
        for veh, body in vehicles:
            for key in (ls.fcu_key(veh), ls.fcc_key(veh), ls.mocap_key(body)):
                self._subs.append(s.declare_subscriber(key, self._on_mark(key)))
        self._grant: ls.Grant | None = None
        self._stop = threading.Event()
        threading.Thread(target=self._keepalive, name="lockstep-keepalive", daemon=True).start()

    @classmethod
    def for_vehicle(cls, node: GcsNode, vehicle: str, profile: str | None, watch=None
                    ) -> LockstepLink:
        loops = load_description(vehicle, profile).sim.get("loops", {}) or {}
        return cls(node, [(vehicle, node.body)], float(loops.get("physics_hz", 1000.0)),
                   watch=watch)

    # ---- marks and grants ---------------------------------------------------------------
    def _on_mark(self, key: str):
        def on(sample) -> None:
            m = receive(sample, ls.decode_mark, key,
                        _log())
            if m is not None:
                with self._cond:
                    if m["t"] >= self._marks.get(key, -math.inf):
                        self._marks[key], self._counts[key] = m["t"], m["n"]
                    self._cond.notify_all()
        return on

    def _notify(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def _put(self, g: ls.Grant) -> None:
        self._grant = g
        self._pub.put(g.encode())

    def _keepalive(self) -> None:
        while not self._stop.wait(ls.KEEPALIVE_WALL):
            g = self._grant
            if g is not None:
                self._pub.put(g.encode())

    def _behind(self, horizon: float) -> list[str]:
        """The marks that have not reached what ``horizon`` needs yet."""
        last_tick = ls.io_time(math.ceil(horizon / ls.IO_PERIOD - 1e-9) - 1)
        late = []
        for veh, body in self.vehicles:
            for key, need in ((ls.fcu_key(veh), horizon - self.dt / 2),
                              (ls.fcc_key(veh), last_tick - 1e-9),
                              (ls.mocap_key(body), last_tick - 1e-9)):
                if self._marks.get(key, -math.inf) < need:
                    late.append(key)
            got = self.node.received  # what the marks say was published must be in
            n_fcc, n_cam = self._counts.get(ls.fcc_key(veh), {}), \
                self._counts.get(ls.mocap_key(body), {})
            if got["status"] < n_fcc.get("status", 0) or \
                    got["setpoint"] < n_fcc.get("setpoints", 0):
                late.append(ls.fcc_key(veh))
            if got["mocap"] < n_cam.get("poses", 0):
                late.append(ls.mocap_key(body))
        return late

    def wait_ready(self, timeout: float) -> None:
        """Until fcu-sim, the FCC and the cameras of every vehicle have said they are there."""
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                missing = [k for veh, body in self.vehicles for k in
                           (ls.fcu_key(veh), ls.fcc_key(veh), ls.mocap_key(body))
                           if k not in self._marks]
                if not missing:
                    return
                if time.monotonic() > end:
                    raise ArenaLostError(_who(missing[0]), "lockstep: no word from "
                                         f"{', '.join(missing)} within {timeout:g} s: are gcs "
                                         "mocap, fcu-sim and fcc running with --lockstep?")
                self._cond.release()
                try:
                    self.check()
                finally:
                    self._cond.acquire()
                self._cond.wait(0.1)

    # ---- ArenaLink ----------------------------------------------------------------------
    def now(self) -> float:
        return self.t if not self.released else self.node.clock.now()

    def check(self) -> None:
        try:
            if self.watch is not None:
                self.watch()
        except ArenaLostError:
            self.release()
            raise

    def command(self, cmd) -> None:
        """Send ``cmd``; the next grant tells the FCC how many to wait for."""
        if not self.released:
            self.sent[self.node.vehicle] += 1
        self.node.command(cmd)

    def release(self) -> None:
        """End lockstep: every process runs free at its ``--speed`` from now on."""
        if not self.released:
            self.released = True
            self.seq += 1
            self._put(ls.Grant(self.t, self.seq, release=True, n=dict(self.sent)))
            self.node.heartbeat = True

    def advance(self, seconds: float) -> None:
        if self.released:
            super().advance(seconds)
            return
        if seconds <= 0:
            return
        target = round((self.t + seconds) / self.dt) * self.dt
        if target <= self.t:
            return
        self.seq += 1
        self._put(ls.Grant(target, self.seq, n=dict(self.sent)))
        w0 = time.monotonic()
        progress, seen = w0, dict(self._marks)
        with self._cond:
            while True:
                late = self._behind(target)
                if not late:
                    break
                now = time.monotonic()
                if self._marks != seen:
                    progress, seen = now, dict(self._marks)
                if now - progress > WAIT_WALL:
                    self.release()
                    raise ArenaLostError(_who(late[0]), f"lockstep: {late[0]} stopped at "
                                         f"{self._marks.get(late[0], -math.inf):.3f} s (sim), "
                                         f"{target:.3f} s granted, nothing for "
                                         f"{WAIT_WALL:g} s of wall time")
                self._cond.release()
                try:
                    self.check()
                finally:
                    self._cond.acquire()
                self._cond.wait(0.1)
        self.t = target
        self.grant_wall_total += time.monotonic() - w0
        self.granted_total += seconds

    def close(self) -> None:
        self._stop.set()
        for s in self._subs:
            s.undeclare()


def _who(key: str) -> str:
    return "fcu_sim" if key.endswith("/fcu") else "fcc" if key.endswith("/fcc") else "mocap"


def _log():
    import logging

    return logging.getLogger("gcs")


__all__ = ["LockstepLink", "WAIT_WALL"]

"""The GCS's side of the arena's lockstep (:mod:`learnfly.lockstep`, docs/contracts.md).

:class:`ArenaClock` is the arena's one sim clock seen from the GCS: it grants horizons on
``learnfly/lockstep/grant`` (repeated every :data:`learnfly.lockstep.KEEPALIVE_WALL` s of
wall time, the GCS's sign of life) and knows the arena has reached one when, for every
vehicle, fcu-sim reached it, the FCC finished its last tick before it and the cameras
published that tick, and the messages their marks count are in: every message of the ticks
before the horizon has then arrived. Several mission runners may share one clock (a fleet,
:mod:`gcs.fleet`): each asks for its own horizon, the clock grants the smallest, so the
arena stops at every instant one of them acts on and each vehicle flies as it would alone.

:class:`LockstepLink` is one vehicle's :class:`gcs.process.ZenohLink` on that clock. A lost
process (the launcher's watch, or no progress for :data:`WAIT_WALL` s) releases the arena
(every process then runs free at ``--speed``) before :class:`ArenaLostError` is raised, so
that the landing that follows works as in a free-running arena.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

from gcs.process import ArenaLostError, GcsNode, ZenohLink
from learnfly import lockstep as ls
from learnfly.messages import receive
from learnfly.vehicle import load_description

WAIT_WALL = 2 * ls.SILENT_WALL + 5.0  # s of wall without progress: a participant is gone
# s of sim time: the longest grant, so that the log (flushed every 0.2 s of sim time) and
# the GCS never run more than this behind the arena (a killed GCS loses at most this)
MAX_STEP = 0.1
# each stream GcsNode counts -> (the mark that counts it: 0 fcu-sim's, 1 the FCC's, 2 the
# cameras', its name in that mark's n)
COUNTED = {"truth": (0, "truth"), "telemetry": (0, "telemetry"), "status": (1, "status"),
           "setpoint": (1, "setpoints"), "mocap": (2, "poses")}
log = logging.getLogger("gcs")


def physics_dt(vehicle: str, profile: str | None = None) -> float:
    """The vehicle's physics tick (s): horizons are whole ticks, as ``Simulation.run``."""
    loops = load_description(vehicle, profile).sim.get("loops", {}) or {}
    return 1.0 / float(loops.get("physics_hz", 1000.0))


class ArenaClock:
    """The arena's sim clock, granted by this GCS (see the module docstring)."""

    def __init__(self, session, dt: float, watch: Callable[[], None] | None = None):
        self.dt = dt
        self.t = 0.0
        self.watch = watch
        self.seq = 0
        self.released = False
        self.nodes: dict[str, GcsNode] = {}
        self.sent: dict[str, int] = {}  # commands per vehicle
        self.wants: dict[int, float] = {}  # horizon asked by each runner (id of its link)
        self.on_reached: list[Callable[[float], None]] = []  # e.g. the separation check
        self.max_step = MAX_STEP  # s of sim time: the longest grant
        self._marks: dict[str, float] = {}
        self._counts: dict[str, dict[str, int]] = {}
        self._keyed: dict[str, tuple[str, str, str]] = {}  # vehicle -> its three mark keys
        self._role: dict[str, int] = {}  # mark key -> 0 fcu-sim, 1 FCC, 2 cameras
        self._pending: float | None = None  # the horizon _reach waits for (None: none)
        self._news = 0  # wake-ups so far: a waiter that let go of the lock sees one it missed
        self._cond = threading.Condition()
        self._driving = False
        self._session = session
        self._pub = session.declare_publisher(ls.GRANT_KEY)
        self._subs: list = []
        self._grant: ls.Grant | None = None
        self._stop = threading.Event()
        threading.Thread(target=self._keepalive, name="lockstep-keepalive", daemon=True).start()

    def add(self, node: GcsNode) -> None:
        """Track ``node``'s vehicle (its fcu-sim, FCC and cameras)."""
        self.nodes[node.vehicle] = node
        self.sent.setdefault(node.vehicle, 0)
        node.heartbeat = False  # the grants are the GCS's sign of life
        node.on_receive = lambda kind: self._counted(node, kind)
        keys = ls.fcu_key(node.vehicle), ls.fcc_key(node.vehicle), ls.mocap_key(node.body)
        self._keyed[node.vehicle] = keys
        self._role.update({key: i for i, key in enumerate(keys)})
        for key in keys:
            self._subs.append(self._session.declare_subscriber(key, self._on_mark(key)))

    def _keys(self, node: GcsNode) -> tuple[str, str, str]:
        """fcu-sim's, the FCC's and the cameras' mark keys of ``node``'s vehicle."""
        return self._keyed[node.vehicle]

    # ---- marks and grants ---------------------------------------------------------------
    def _on_mark(self, key: str):
        def on(sample) -> None:
            m = receive(sample, ls.decode_mark, key, log)
            if m is not None:
                with self._cond:
                    if m["t"] >= self._marks.get(key, -math.inf):
                        self._marks[key], self._counts[key] = m["t"], m["n"]
                        if self._pending is None or \
                                m["t"] >= self._needs(self._pending)[self._role[key]]:
                            self._wake()
        return on

    def _counted(self, node: GcsNode, kind: str) -> None:
        """``node`` counted a sample of ``kind``: wake the waiter if that stream has just
        caught up with its mark's count (only then can the horizon be reached)."""
        role, name = COUNTED[kind]
        with self._cond:
            if self._pending is None or node.received[kind] == \
                    self._counts.get(self._keys(node)[role], {}).get(name, 0):
                self._wake()

    def _wake(self) -> None:
        """Wake every waiter (lock held)."""
        self._news += 1
        self._cond.notify_all()

    def _put(self, g: ls.Grant) -> None:
        self._grant = g
        self._pub.put(g.encode())

    def _keepalive(self) -> None:
        while not self._stop.wait(ls.KEEPALIVE_WALL):
            g = self._grant
            if g is not None:
                self._pub.put(g.encode())

    def _needs(self, horizon: float) -> tuple[float, float, float]:
        """The least mark of fcu-sim, the FCC and the cameras that reaches ``horizon``."""
        last_tick = ls.io_time(math.ceil(horizon / ls.IO_PERIOD - 1e-9) - 1)
        return horizon - self.dt / 2, last_tick - 1e-9, last_tick - 1e-9

    def _behind(self, horizon: float) -> list[str]:
        """The marks (or counted messages) the arena still owes for ``horizon``."""
        needs = self._needs(horizon)
        late = []
        for node in self.nodes.values():
            keys = self._keys(node)
            late += [key for key, need in zip(keys, needs, strict=True)
                     if self._marks.get(key, -math.inf) < need]
            # the counted messages are logged before the horizon moves: a kill loses little
            late += [keys[role] for kind, (role, name) in COUNTED.items()
                     if node.received[kind] < self._counts.get(keys[role], {}).get(name, 0)]
        return late

    def _checked_wait(self) -> None:
        """Wait on the condition for news (lock held), with the launcher's watch."""
        news = self._news
        self._cond.release()
        try:
            self.check()
        finally:
            self._cond.acquire()
        if self._news == news:  # else the news came while the lock was free
            self._cond.wait(0.1)

    def check(self) -> None:
        try:
            if self.watch is not None:
                self.watch()
        except ArenaLostError:
            self.release()
            raise

    def wait_ready(self, timeout: float) -> None:
        """Until every vehicle's fcu-sim, FCC and cameras have said they are there."""
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                missing = [k for node in self.nodes.values() for k in self._keys(node)
                           if k not in self._marks]
                if not missing:
                    return
                if time.monotonic() > end:
                    raise ArenaLostError(_who(missing[0]), "lockstep: no word from "
                                         f"{', '.join(missing)} within {timeout:g} s: are gcs "
                                         "mocap, fcu-sim and fcc running with --lockstep?")
                self._checked_wait()

    def release(self) -> None:
        """End lockstep: every process runs free at its ``--speed`` from now on."""
        with self._cond:
            if self.released:
                return
            self.released = True
            self.seq += 1
            self._put(ls.Grant(self.t, self.seq, release=True, n=dict(self.sent)))
            for node in self.nodes.values():
                node.heartbeat = True
            self._wake()

    def command(self, node: GcsNode, cmd) -> None:
        with self._cond:
            if not self.released:
                self.sent[node.vehicle] += 1
        node.command(cmd)

    # ---- advancing ----------------------------------------------------------------------
    def join(self, who: int) -> None:
        with self._cond:
            self.wants[who] = self.t

    def leave(self, who: int) -> None:
        """A runner is done: the others no longer wait for it."""
        with self._cond:
            self.wants.pop(who, None)
            self._wake()

    def advance_all(self, target: float) -> None:
        """Every runner at ``target`` (before the runners start: the arena's first second)."""
        with self._cond:
            for who in self.wants:
                self.wants[who] = target
        self.advance_to(next(iter(self.wants)), target)

    def advance_to(self, who: int, target: float) -> None:
        """Until the arena has reached ``target`` (it stops earlier for other runners)."""
        with self._cond:
            self.wants[who] = target
            self._wake()
            while self.t < target - self.dt / 2 and not self.released:
                if self._driving:
                    self._cond.wait(0.1)
                    continue
                self._driving = True
                try:
                    step = round((self.t + self.max_step) / self.dt) * self.dt \
                        if math.isfinite(self.max_step) else math.inf
                    self._reach(min(min(self.wants.values()), step))
                finally:
                    self._driving = False
                    self._wake()
        if self.released:
            raise ArenaLostError("arena", "lockstep released")

    def _reach(self, horizon: float) -> None:
        """Grant ``horizon`` and wait until the arena is there (lock held)."""
        if horizon <= self.t + self.dt / 2:
            self._cond.wait(0.05)  # another runner has not asked yet
            return
        self.seq += 1
        self._pending = horizon
        try:
            self._put(ls.Grant(horizon, self.seq, n=dict(self.sent)))
            self._await(horizon)
        finally:
            self._pending = None
        self.t = horizon
        for fn in self.on_reached:
            fn(horizon)

    def _await(self, horizon: float) -> None:
        """Until the arena has reached ``horizon`` (lock held); release it and raise
        :class:`ArenaLostError` after :data:`WAIT_WALL` s without progress."""
        progress, seen = time.monotonic(), dict(self._marks)
        while True:
            late = self._behind(horizon)
            if not late:
                return
            now = time.monotonic()
            if self._marks != seen:
                progress, seen = now, dict(self._marks)
            if now - progress > WAIT_WALL:
                self._cond.release()
                try:
                    self.release()
                finally:
                    self._cond.acquire()
                raise ArenaLostError(_who(late[0]), f"lockstep: {late[0]} stopped at "
                                     f"{self._marks.get(late[0], -math.inf):.3f} s (sim), "
                                     f"{horizon:.3f} s granted, nothing for {WAIT_WALL:g} s "
                                     "of wall time")
            self._checked_wait()

    def close(self) -> None:
        self._stop.set()
        for s in self._subs:
            s.undeclare()


class LockstepLink(ZenohLink):
    """One vehicle's :class:`ArenaLink` on an :class:`ArenaClock` (see the module
    docstring)."""

    def __init__(self, node: GcsNode, clock: ArenaClock, watch=None):
        super().__init__(node, watch=watch)
        self.clock = clock
        clock.join(id(self))

    def now(self) -> float:
        return self.clock.t if not self.clock.released else self.node.clock.now()

    @property
    def released(self) -> bool:
        return self.clock.released

    def check(self) -> None:
        self.clock.check()

    def command(self, cmd) -> None:
        """Send ``cmd``; the next grant tells the FCC how many to wait for."""
        self.clock.command(self.node, cmd)

    def advance(self, seconds: float) -> None:
        if self.released:
            super().advance(seconds)
            return
        if seconds > 0:
            dt = self.clock.dt
            self.clock.advance_to(id(self), round((self.now() + seconds) / dt) * dt)

    def leave(self) -> None:
        self.clock.leave(id(self))

    def _delivered(self) -> float:
        """Capture times up to this were delivered before the horizon (the emulator's rule:
        a frame is due ``latency`` after its capture); the cameras may be a tick ahead."""
        last_tick = ls.io_time(math.ceil(self.clock.t / ls.IO_PERIOD - 1e-9) - 1)
        return last_tick - self.node.arena.mocap.latency + 1e-12

    def frames_since(self, t0: float):
        t, p = super().frames_since(t0)
        if self.released:
            return t, p
        keep = t <= self._delivered()
        return t[keep], p[keep]

    def health_data(self, t0: float, t1: float):
        sp, mc, modes, pacing = super().health_data(t0, t1)
        if not self.released:
            cut = self._delivered()
            mc = [c for c in mc if c <= cut]
        return sp, mc, modes, pacing


def _who(key: str) -> str:
    return "fcu_sim" if key.endswith("/fcu") else "fcc" if key.endswith("/fcc") else "mocap"


__all__ = ["ArenaClock", "LockstepLink", "WAIT_WALL", "physics_dt"]

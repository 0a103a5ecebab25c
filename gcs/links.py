"""The arena links a mission flies through (:class:`gcs.runner.ArenaLink`).

* ``inprocess``: every core in this process on sim time (:class:`InProcessLink` over
  :class:`gcs.inprocess.InProcessArena`), fast and deterministic;
* ``spawn``: start ``gcs mocap``, ``fcu-sim`` and ``fcc`` (:mod:`gcs.launcher`), then
  talk to them over Zenoh (:class:`gcs.process.ZenohLink`);
* ``attach``: the three processes were started by hand; Zenoh only.

:func:`open_link` is a context manager: whatever it started is stopped on leaving it,
also on errors and Ctrl-C. Both links log the same channels (:mod:`gcs.logwire`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs.arena import Arena
from gcs.logwire import wire_inprocess
from learnfly import arena_secret
from learnfly import commands as cmds

KINDS = ("inprocess", "spawn", "attach")


@dataclass(frozen=True)
class LinkOptions:
    """How to reach the arena (``gcs fly`` / ``gcs transfer`` flags)."""

    kind: str = "inprocess"  # inprocess | spawn | attach
    speed: float = 1.0  # sim time / wall time (processes only)
    instance: int = 0  # fcu-sim instance (MAVLink ports)
    zenoh_port: int = 7447
    zenoh_endpoint: str | None = None  # the hub's endpoint (default tcp/127.0.0.1:zenoh_port)
    allow_remote: bool = False  # endpoints off loopback (--allow-remote; needs the secret)
    api_port: int | None = None  # MAVLink API link (default 14540 + instance)
    fcc_port: int | None = None  # the FCC on fcu-sim's onboard link instead (gcs up)
    fcu_extra: tuple[str, ...] = field(default_factory=tuple)
    wait: float = 60.0  # wall s to wait for the vehicle
    truth_hz: float = 250.0  # in-process truth logging rate
    lockstep: bool = False  # processes only: one sim clock for the arena (learnfly.lockstep)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"LinkOptions.kind = {self.kind!r}, must be one of {KINDS}")
        if not self.speed > 0:
            raise ValueError(f"LinkOptions.speed = {self.speed}, must be > 0")

    @property
    def zenoh(self) -> str:
        return self.zenoh_endpoint or f"tcp/127.0.0.1:{self.zenoh_port}"


class InProcessLink:
    """:class:`gcs.runner.ArenaLink` over :class:`gcs.inprocess.InProcessArena`. Like
    :class:`gcs.process.ZenohLink` it knows the FCU only from the FCC's status messages
    (:attr:`InProcessArena.statuses`), so both links see the same modes at the same
    instants."""

    def __init__(self, arena):
        self.arena = arena

    def health_data(self, t0: float, t1: float):
        """(set-point times, mocap capture times, (t, mode, in_air) samples) in [t0, t1]."""
        sp = [r.t for r in self.arena.fcc.sent if t0 <= r.t <= t1]
        mc = [f.capture_time for f in self.arena.frames if t0 <= f.capture_time <= t1]
        modes = [(t, str(s.get("fcu_mode")), bool(s.get("in_air")))
                 for t, s in self.arena.statuses if t0 <= t <= t1]
        return sp, mc, modes

    def now(self) -> float:
        return self.arena.sim.t

    def command(self, cmd: cmds.Command) -> None:
        self.arena.command(cmd)

    def advance(self, seconds: float) -> None:
        if seconds > 0:
            self.arena.run(seconds)

    def frames_since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        return frames_since(self.arena.frames, t0)

    def _status(self, key: str, default=None):
        return self.arena.status().get(key, default)

    def flying(self) -> bool:
        return bool(self._status("in_air", False))

    def mode(self) -> str:
        return str(self._status("fcu_mode", "UNKNOWN"))

    def landed(self) -> bool:
        return not self.flying()

    def armed(self) -> bool:
        return bool(self._status("armed", False))

    def controller(self) -> str:
        return str(self._status("controller", "px4"))


def frames_since(frames, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """(capture times, positions) of the frames captured at ``t0`` or later (``frames`` in
    arrival order, capture times rising)."""
    k = len(frames)
    while k > 0 and frames[k - 1].capture_time >= t0:
        k -= 1
    sel = [frames[i] for i in range(k, len(frames))]
    return (np.array([f.capture_time for f in sel]),
            np.array([f.position for f in sel]).reshape(-1, 3))


@contextmanager
def open_link(vehicle: str, profile: str | None, arena: Arena, seed: int, opts: LinkOptions,
              flog, run_dir: Path, progress=print,
              start: tuple[float, float] = (0.0, 0.0)) -> Iterator:
    """An :class:`ArenaLink` to ``vehicle`` in ``arena``, logging to ``flog`` (None: no
    log); the processes' logs (``spawn``) go to ``run_dir``. A Zenoh link carries its
    ``node`` and ``launcher`` (None unless spawned)."""
    if opts.kind == "inprocess":
        from gcs.inprocess import InProcessArena

        world = InProcessArena(vehicle, arena, seed=seed, profile=profile, start=start)
        if flog is not None:
            wire_inprocess(world, flog, vehicle, opts.truth_hz)
        world.run(1.0)
        yield InProcessLink(world)
        return
    from gcs.launcher import Launcher
    from gcs.process import ArenaLostError, GcsNode, ZenohLink

    launcher = node = None
    try:
        if opts.kind == "spawn":
            run_dir.mkdir(parents=True, exist_ok=True)
            secret = arena_secret.for_run(run_dir)  # issue 15: an authenticated arena
            launcher = Launcher(run_dir, vehicle, profile, opts.speed, seed, opts.instance,
                                zenoh=opts.zenoh, fcu_extra=list(opts.fcu_extra),
                                api_port=opts.api_port, arena=arena.source,
                                lockstep=opts.lockstep, start_at=start,
                                secret=secret.path, allow_remote=opts.allow_remote,
                                fcc_port=opts.fcc_port).start()
        node = GcsNode(arena, vehicle, speed=opts.speed, flightlog=flog,
                       connect=[opts.zenoh], allow_remote=opts.allow_remote,
                       secret=launcher.secret if launcher is not None else None)
        watch = launcher.check if launcher is not None else None
        if opts.lockstep:
            from gcs.lockstep_link import ArenaClock, LockstepLink, physics_dt

            node.heartbeat = False  # the grants are the GCS's sign of life
            node.start()
            progress(f"waiting for {vehicle} (lockstep: gcs mocap, fcu-sim and fcc, up to "
                     f"{opts.wait:.0f} s)")
            clock = ArenaClock(node._session, physics_dt(vehicle, profile), watch=watch)
            clock.add(node)
            link = LockstepLink(node, clock, watch=watch)
            link.launcher = launcher
            try:
                clock.wait_ready(opts.wait)
                link.advance(1.0)  # as the in-process arena: mocap flows, the EKF converges
                yield link
            finally:
                clock.close()
            return
        node.start()
        progress(f"waiting for {vehicle} (world truth and FCC status, up to "
                 f"{opts.wait:.0f} s)")
        t0 = time.monotonic()
        while not node.wait_for_vehicle(1.0):
            if launcher is not None:
                launcher.check()
            if time.monotonic() - t0 > opts.wait:
                raise ArenaLostError("arena", "no world truth or FCC status: are gcs mocap, "
                                     "fcu-sim and fcc running (or use --spawn)?")
        link = ZenohLink(node, watch=watch)
        link.launcher = launcher
        link.advance(1.0)  # mocap flows, the FCU's estimator converges on the vision
        yield link
    finally:
        if node is not None:
            node.close()
        if launcher is not None:
            launcher.stop()


__all__ = ["InProcessLink", "KINDS", "LinkOptions", "open_link"]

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
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs.arena import Arena
from gcs.logwire import wire_inprocess
from learnfly import arena_secret
from learnfly import commands as cmds
from learnfly.px4 import LandedState

KINDS = ("inprocess", "spawn", "attach")


@dataclass(frozen=True)
class LinkOptions:
    """How to reach the arena (``gcs fly`` / ``gcs transfer`` flags)."""

    kind: str = "inprocess"  # inprocess | spawn | attach
    speed: float = 1.0  # sim time / wall time (processes only)
    instance: int = 0  # fcu-sim instance (MAVLink ports)
    zenoh_port: int = 7447
    api_port: int | None = None  # MAVLink API link (default 14540 + instance)
    fcu_extra: tuple[str, ...] = field(default_factory=tuple)
    wait: float = 60.0  # wall s to wait for the vehicle
    truth_hz: float = 250.0  # in-process truth logging rate

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"LinkOptions.kind = {self.kind!r}, must be one of {KINDS}")
        if not self.speed > 0:
            raise ValueError(f"LinkOptions.speed = {self.speed}, must be > 0")

    @property
    def zenoh(self) -> str:
        return f"tcp/127.0.0.1:{self.zenoh_port}"


class InProcessLink:
    """:class:`gcs.runner.ArenaLink` over :class:`gcs.inprocess.InProcessArena`; the FCU's
    mode is sampled every 0.05 s of sim time for :meth:`health_data` (read only)."""

    MODE_PERIOD = 0.05  # s of sim time

    def __init__(self, arena):
        self.arena = arena
        self.modes: deque[tuple[float, str, bool]] = deque(maxlen=100_000)
        arena.sim.add_task(self.MODE_PERIOD, self._sample_mode, "trial-health")

    def _sample_mode(self, sim, t: float) -> None:
        self.modes.append((t, sim.nav_state.name, sim.landed_state == LandedState.IN_AIR))

    def health_data(self, t0: float, t1: float):
        """(set-point times, mocap capture times, (t, mode, in_air) samples) in [t0, t1]."""
        sp = [r.t for r in self.arena.fcc.sent if t0 <= r.t <= t1]
        mc = [f.capture_time for f in self.arena.frames if t0 <= f.capture_time <= t1]
        return sp, mc, [m for m in self.modes if t0 <= m[0] <= t1]

    def now(self) -> float:
        return self.arena.sim.t

    def command(self, cmd: cmds.Command) -> None:
        self.arena.command(cmd)

    def advance(self, seconds: float) -> None:
        if seconds > 0:
            self.arena.run(seconds)

    def frames_since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        frames = self.arena.frames
        k = len(frames)
        while k > 0 and frames[k - 1].capture_time >= t0:
            k -= 1
        sel = frames[k:]
        return (np.array([f.capture_time for f in sel]),
                np.array([f.position for f in sel]).reshape(-1, 3))

    def flying(self) -> bool:
        return self.arena.sim.landed_state == LandedState.IN_AIR

    def mode(self) -> str:
        return self.arena.sim.nav_state.name

    def landed(self) -> bool:
        return self.arena.sim.landed_state == LandedState.ON_GROUND

    def armed(self) -> bool:
        return self.arena.sim.armed

    def controller(self) -> str:
        return str(self.arena.fcc.status().get("controller", "px4"))


@contextmanager
def open_link(vehicle: str, profile: str | None, arena: Arena, seed: int, opts: LinkOptions,
              flog, run_dir: Path, progress=print) -> Iterator:
    """An :class:`ArenaLink` to ``vehicle`` in ``arena``, logging to ``flog`` (None: no
    log); the processes' logs (``spawn``) go to ``run_dir``. A Zenoh link carries its
    ``node`` and ``launcher`` (None unless spawned)."""
    if opts.kind == "inprocess":
        from gcs.inprocess import InProcessArena

        world = InProcessArena(vehicle, arena, seed=seed, profile=profile)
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
                                api_port=opts.api_port,
                                arena=arena.source, secret=secret.path).start()
        node = GcsNode(arena, vehicle, speed=opts.speed, flightlog=flog,
                       connect=[opts.zenoh],
                       secret=launcher.secret if launcher is not None else None).start()
        progress(f"waiting for {vehicle} (world truth and FCC status, up to "
                 f"{opts.wait:.0f} s)")
        t0 = time.monotonic()
        while not node.wait_for_vehicle(1.0):
            if launcher is not None:
                launcher.check()
            if time.monotonic() - t0 > opts.wait:
                raise ArenaLostError("arena", "no world truth or FCC status: are gcs mocap, "
                                     "fcu-sim and fcc running (or use --spawn)?")
        link = ZenohLink(node, watch=launcher.check if launcher is not None else None)
        link.launcher = launcher
        link.advance(1.0)  # mocap flows, the FCU's estimator converges on the vision
        yield link
    finally:
        if node is not None:
            node.close()
        if launcher is not None:
            launcher.stop()


__all__ = ["InProcessLink", "KINDS", "LinkOptions", "open_link"]

"""Several vehicles learning at once in one lockstep arena (``gcs fleet FLEET.yaml``).

A fleet file names member missions (each an ordinary mission file, with its own vehicle,
``start`` point, trajectory and learning) and a minimum separation::

    mission: fleet_antx_adam0
    arena: flyart
    members: [eight_antx_south.yaml, eight_adam0_north.yaml]
    min_separation: 1.0      # m between any two vehicles (true positions)
    seed: 0                  # member i flies with seed + i (as it would alone)

One ``gcs mocap`` tracks every body, each vehicle gets its own ``fcu-sim`` (instance i)
and ``fcc``, and every process runs on one :class:`gcs.lockstep_link.ArenaClock`. Each
member's :class:`gcs.runner.MissionRunner` runs in its own thread and asks the clock for its
own horizons; the clock grants the smallest (at most :data:`CHECK_PERIOD` ahead, the
separation check's period), so the arena stops at every instant one runner acts on and
each vehicle flies exactly as it does alone (``gcs fly MEMBER.yaml --inprocess --seed
seed+i``). A separation below ``min_separation`` lands every vehicle and stops the fleet
(exit 1). One MCAP holds every vehicle's channels and iteration records.
"""

from __future__ import annotations

import sys
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gcs.arena import Arena, available_arenas, load_arena
from gcs.mission import Mission, load_mission, safe_stem
from learnfly.config import ConfigError, Section, load_yaml, raise_all

CHECK_PERIOD = 0.1  # s of sim time between two separation checks
MAX_MEMBERS = 4


@dataclass(frozen=True)
class Fleet:
    name: str
    source: str
    arena: Arena
    members: tuple[Mission, ...]
    min_separation: float
    seed: int
    log_dir: str


def load_fleet(path: str | Path) -> Fleet:
    """Load and validate a fleet file and its members (:class:`ConfigError` naming the
    field; every error at once)."""
    path = Path(path)
    errors: list[ConfigError] = []
    s = Section(load_yaml(path), str(path), errors=errors)
    name = s.name("mission", safe_stem(path))
    arena = None
    with s.collect():
        arena = load_arena(s.text("arena", "flyart", choices=available_arenas()))
    files = s.raw("members", None)
    sep = s.number("min_separation", 1.0, min=0.1, max=10.0)
    seed = s.integer("seed", 0, min=0)
    lg = s.section("logging", {})
    log_dir = lg.text("dir", "runs")
    lg.finish()
    s.finish()
    raise_all(s.source, errors)
    if not isinstance(files, list) or not 2 <= len(files) <= MAX_MEMBERS or \
            not all(isinstance(f, str) for f in files):
        raise ConfigError(s.source, "members", f"= {str(files)[:80]}: must list 2 to "
                          f"{MAX_MEMBERS} mission files")
    members = []
    for i, f in enumerate(files):
        member = path.parent / f if not Path(f).is_absolute() else Path(f)
        m = load_mission(member)
        if m.arena.name != arena.name:
            raise ConfigError(s.source, f"members[{i}]", f"{f} flies in arena "
                              f"{m.arena.name!r}, the fleet in {arena.name!r}")
        if m.vehicle not in arena.bodies.values():
            raise ConfigError(s.source, f"members[{i}]", f"vehicle {m.vehicle!r} is no body "
                              f"of arena {arena.name!r} ({sorted(arena.bodies.values())})")
        members.append(replace(m, seed=seed + i))
    vehicles = [m.vehicle for m in members]
    if len(set(vehicles)) != len(vehicles):
        raise ConfigError(s.source, "members", f"vehicles {vehicles} must differ (one body "
                          "each in the arena)")
    _check_apart(s.source, members, sep)
    return Fleet(name, str(path), arena, tuple(members), sep, seed, log_dir)


def _check_apart(source: str, members: list[Mission], sep: float) -> None:
    """Start points and reference trajectories must keep ``sep`` between every pair."""
    paths = []
    for m in members:
        t = np.arange(0.0, m.trajectory.duration + 0.05, 0.05)
        paths.append(np.vstack([np.array([[*m.start, 0.0]])[:, :2],
                                m.trajectory.position(t)[:, :2]]))
    for i in range(len(members)):
        for j in range(i + 1, len(members)):
            a, b = paths[i], paths[j]
            d = float(np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)))
            if d < sep + 0.5:
                raise ConfigError(source, "members", f"{members[i].name} and "
                                  f"{members[j].name} come within {d:.2f} m of each other; "
                                  f"min_separation {sep:g} m plus 0.5 m of tracking margin "
                                  "needed")


class SeparationGuard:
    """Checks the vehicles' true positions at each horizon; lands them all if two come
    closer than ``min_separation``."""

    def __init__(self, fleet: Fleet, links: dict[str, object], say=print):
        self.fleet, self.links, self.say = fleet, links, say
        self.closest = float("inf")
        self.violated: str | None = None

    def __call__(self, t: float) -> None:
        from learnfly import commands as cmds

        names = list(self.links)
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                a = self.links[names[i]].node.truth_position
                b = self.links[names[j]].node.truth_position
                d = float(np.linalg.norm(a - b))
                if not np.isfinite(d):
                    continue
                self.closest = min(self.closest, d)
                if d < self.fleet.min_separation and self.violated is None:
                    self.violated = (f"{names[i]} and {names[j]} {d:.2f} m apart at {t:.2f} s, "
                                     f"less than min_separation {self.fleet.min_separation:g} m")
                    self.say(f"separation lost: {self.violated}: landing every vehicle")
                    for link in self.links.values():
                        link.clock.command(link.node, cmds.Land())


def fly_fleet(path: str, link_opts, seed: int | None = None, out: str | None = None,
              ports: list[tuple[int, int, int, int]] | None = None) -> int:
    """``gcs fleet``: every member mission at once in one lockstep arena; the exit code as
    ``gcs fly`` (0 done, 1 aborted or lost, 2 refused, 3 a trial stayed invalid).
    ``ports``: each member's (API, API bind, GCS, GCS bind) UDP ports (default: from the
    instance numbers)."""
    from gcs.flightlog import FlightLog
    from gcs.launcher import Launcher
    from gcs.lockstep_link import ArenaClock, LockstepLink, physics_dt
    from gcs.process import ArenaLostError, GcsNode
    from gcs.runner import MissionAbortedError, MissionRunner
    from gcs.session import run_dir_for

    try:
        fleet = load_fleet(path)
    except ConfigError as exc:
        print(f"gcs fleet: mission refused: {exc}", file=sys.stderr)
        return 2
    if ports is not None and len(ports) != len(fleet.members):
        print(f"gcs fleet: {len(ports)} --vehicle-ports for {len(fleet.members)} members",
              file=sys.stderr)
        return 2
    if seed is not None:
        fleet = replace(fleet, seed=seed, members=tuple(
            replace(m, seed=seed + i) for i, m in enumerate(fleet.members)))
    run_dir = Path(out) if out else run_dir_for(fleet.log_dir, fleet.name)
    run_dir.mkdir(parents=True, exist_ok=True)
    vehicles = [m.vehicle for m in fleet.members]
    print(f"gcs fleet: {fleet.name}: {', '.join(vehicles)} in one lockstep arena; run "
          f"directory {run_dir}")
    w0 = time.monotonic()
    flog = FlightLog(run_dir, run_info={"mission": fleet.name, "source": fleet.source,
                                        "seed": fleet.seed, "mode": "fleet"}).open()
    from learnfly import arena_secret

    secret = arena_secret.for_run(run_dir)  # one authenticated arena for the whole fleet
    results: dict[str, object] = {}
    errors: dict[str, BaseException] = {}
    with ExitStack() as stack:
        stack.callback(flog.close)
        launchers = []
        for i, m in enumerate(fleet.members):
            sub = run_dir / m.vehicle
            sub.mkdir(exist_ok=True)
            api = None if link_opts.api_port is None else link_opts.api_port + i
            extra = list(link_opts.fcu_extra)
            if ports is not None:
                api = ports[i][0]
                extra += [f"--api-bind-port={ports[i][1]}", f"--gcs-port={ports[i][2]}",
                          f"--gcs-bind-port={ports[i][3]}"]
            la = Launcher(sub, m.vehicle, m.profile, link_opts.speed, m.seed,
                          link_opts.instance + i, zenoh=link_opts.zenoh, fcu_extra=extra,
                          arena=fleet.arena.source, lockstep=True, start_at=m.start,
                          mocap=i == 0, tracked=vehicles, api_port=api, secret=secret.path,
                          allow_remote=link_opts.allow_remote)
            if i == 0:  # the cameras with the body seeds of the members: seed + 1 + i
                la.seed = fleet.seed
            launchers.append(la.start())
            stack.callback(la.stop)
        # one lock for the shared log: each node writes from its own Zenoh threads
        lock = threading.Lock()
        nodes = []
        for m in fleet.members:
            node = GcsNode(fleet.arena, m.vehicle, speed=link_opts.speed, flightlog=flog,
                           connect=[link_opts.zenoh], secret=secret.path,
                           allow_remote=link_opts.allow_remote)
            node._lock = lock
            node.heartbeat = False
            nodes.append(node.start())
            stack.callback(node.close)

        def watch() -> None:
            for la in launchers:
                la.check()

        clock = ArenaClock(nodes[0]._session, physics_dt(vehicles[0], fleet.members[0].profile),
                           watch=watch)
        stack.callback(clock.close)
        for node in nodes:
            clock.add(node)
        links = {n.vehicle: LockstepLink(n, clock, watch=watch) for n in nodes}
        guard = SeparationGuard(fleet, links, say=lambda t: print(f"gcs fleet: {t}"))
        clock.on_reached.append(guard)
        clock.max_step = CHECK_PERIOD
        try:
            clock.wait_ready(link_opts.wait)
            clock.advance_all(1.0)  # as the in-process arena: mocap flows, the EKF converges
        except ArenaLostError as exc:
            print(f"gcs fleet: arena lost: {exc}", file=sys.stderr)
            return 1

        def fly(m: Mission) -> None:
            link = links[m.vehicle]

            def say(text: str, v: str = m.vehicle) -> None:
                print(f"[{v}] {text}", flush=True)
            try:
                results[m.vehicle] = MissionRunner(m, link, flightlog=flog, progress=say).run()
            except BaseException as exc:  # noqa: BLE001 - reported after the join
                errors[m.vehicle] = exc
                try:
                    if not isinstance(exc, ArenaLostError):
                        MissionRunner(m, link, flightlog=flog, progress=say).land()
                except (MissionAbortedError, ArenaLostError):
                    pass
            finally:
                link.leave()

        threads = [threading.Thread(target=fly, args=(m,), name=f"fleet-{m.vehicle}")
                   for m in fleet.members]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    wall = time.monotonic() - w0
    for v in vehicles:
        if v in results:
            e = ", ".join(f"{100 * x:.2f}" for x in results[v].e_pos)
            print(f"gcs fleet: {v}: e_pos per trial [cm]: {e}")
        else:
            print(f"gcs fleet: {v}: {type(errors[v]).__name__}: {errors[v]}", file=sys.stderr)
    sim_t = clock.t
    print(f"gcs fleet: {sim_t:.1f} s of sim time in {wall:.1f} s of wall ({sim_t / wall:.2f}x "
          f"real time, {len(vehicles)} vehicles); closest approach {guard.closest:.2f} m "
          f"(min_separation {fleet.min_separation:g} m)")
    if guard.violated:
        print(f"gcs fleet: stopped: separation lost: {guard.violated}", file=sys.stderr)
        return 1
    return 0 if not errors else 3 if any(type(e).__name__ == "InvalidTrialError"
                                         for e in errors.values()) else 1


__all__ = ["CHECK_PERIOD", "Fleet", "SeparationGuard", "fly_fleet", "load_fleet"]

"""A GCS session: the set-up and tear-down around a mission (``gcs fly``, ``gcs transfer``,
``gcs up``).

:class:`Session` owns the run directory, the :class:`gcs.flightlog.FlightLog` (with the
run's ``/provenance`` written once at the start: mission file, vehicle files, profiles, PX4
parameter snapshots, project version and git revision), the link choice (in-process or
Zenoh, :class:`gcs.links.LinkOptions`), the live Foxglove view (``--live``,
:mod:`gcs.flightlog.live`), spawning the other processes, teardown (always: also on errors
and Ctrl-C) and the review at the end. :mod:`gcs.cli` only parses
arguments and calls :func:`fly`, :func:`transfer` or :func:`up`.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from gcs.arena import Arena
from gcs.flightlog.provenance import collect
from gcs.links import LinkOptions, open_link
from gcs.mission import Mission
from learnfly.config import ConfigError


def run_dir_for(base: str | Path, mission: str) -> Path:
    """A fresh ``<base>/<mission>-<time>`` directory."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    d = Path(base) / f"{mission}-{stamp}"
    k = 1
    while d.exists():
        d = Path(base) / f"{mission}-{stamp}-{k}"
        k += 1
    d.mkdir(parents=True)
    return d


class Session:
    """``with Session(...) as s:`` a run directory and an open log; closed on leaving,
    whatever happened."""

    def __init__(self, name: str, log_dir: str, out: str | Path | None, link: LinkOptions,
                 run_info: dict[str, Any], progress: Callable[[str], None] = print,
                 live: int | None = None):
        self.name, self.log_dir, self.out = name, log_dir, out
        self.live_port = live  # None: no live view; else the Foxglove WebSocket port
        self.live = None
        self.link = link
        self.run_info = run_info
        self.progress = progress
        self.run_dir: Path | None = None
        self.flog = None

    def __enter__(self) -> Session:
        """Open the run directory, the log and the live view (once: entering again is a
        no-op). ``ConfigError`` if the live view's port cannot be served."""
        from gcs.flightlog import FlightLog

        if self.flog is not None:
            return self

        self.run_dir = Path(self.out) if self.out else run_dir_for(self.log_dir, self.name)
        if (self.run_dir / "run.mcap").exists():
            raise ConfigError("gcs", "--out", f"{self.run_dir} already holds a run's log "
                              "(run.mcap): choose another directory or remove it")
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.flog = FlightLog(self.run_dir, run_info={**self.run_info,
                                                      "mode": self.link.kind}).open()
        if self.live_port is not None:
            from gcs.flightlog.live import LiveView

            try:
                pace = self.link.speed if self.link.kind == "inprocess" else None
                self.live = LiveView(self.flog, self.live_port, pace=pace).start()
            except RuntimeError as exc:
                self.flog.close()
                raise ConfigError("gcs", "--live",
                                  f"{self.live_port}: cannot serve: {exc}") from None
            self.progress(f"live view on {self.live.url} (Foxglove: open connection, "
                          f"Foxglove WebSocket; layout layouts/learnfly.json)")
        return self

    def __exit__(self, *exc: object) -> None:
        if self.live is not None:
            self.live.stop()
        if self.flog is not None:
            self.flog.close()

    @property
    def log_path(self) -> Path:
        return self.run_dir / "run.mcap"

    def record_provenance(self, mission_file: str | Path,
                          vehicles: Iterable[tuple[str, str | None]], **extra: Any) -> None:
        rec = collect(mission_file, vehicles, link=self.link.kind, **extra)
        if self.live is not None:  # served before /provenance is advertised
            self.live.set_vehicle_parameters(rec["vehicles"])
        self.flog.log_provenance(0.0, rec)

    def record_arena(self, arena: Arena) -> None:
        """The flight volume on ``/scene/arena`` (for the 3D panel)."""
        self.flog.log_arena(0.0, arena.name, arena.north, arena.east, arena.down)

    @contextmanager
    def arena(self, vehicle: str, profile: str | None, arena: Arena, seed: int, flog=None,
              sub: str | None = None, start: tuple[float, float] = (0.0, 0.0)):
        """An arena link for ``vehicle`` (torn down on leaving); process logs in the run
        directory, or its ``sub`` folder."""
        run_dir = self.run_dir / sub if sub else self.run_dir
        with open_link(vehicle, profile, arena, seed, self.link,
                       self.flog if flog is None else flog, run_dir, self.progress,
                       start=start) as link:
            yield link


def _say(prog: str) -> Callable[[str], None]:
    return lambda text: print(f"{prog}: {text}")


def _load(loader: Callable[[str], Any], path: str, prog: str) -> Any:
    """The loaded mission, or None after printing why it was refused (exit code 2)."""
    try:
        return loader(path)
    except ConfigError as exc:
        print(f"{prog}: mission refused: {exc}", file=sys.stderr)
        return None


def _info(name: str, source: str, seed: int, link: LinkOptions) -> dict[str, Any]:
    return {"mission": name, "source": source, "seed": seed, "speed": link.speed}


def fly(mission_file: str, link: LinkOptions, seed: int | None = None,
        out: str | None = None, live: int | None = None) -> int:
    """``gcs fly``: one learning mission; the exit code (0 done, 1 aborted or a process of
    the arena lost, 2 refused, 3 a trial stayed invalid, 130 interrupted). ``live``: serve
    the log live on that Foxglove WebSocket port (:mod:`gcs.flightlog.live`)."""
    from gcs.mission import load_mission
    from gcs.process import ArenaLostError
    from gcs.review import review
    from gcs.runner import InvalidTrialError, MissionAbortedError, MissionRunner

    m = _load(load_mission, mission_file, "gcs fly")
    if m is None:
        return 2
    seed = m.seed if seed is None else seed
    try:
        s = Session(m.name, m.log_dir, out, link, _info(m.name, m.source, seed, link),
                    _say("gcs fly"), live=live).__enter__()
    except ConfigError as exc:
        print(f"gcs fly: {exc}", file=sys.stderr)
        return 2
    with s:
        print(f"gcs fly: {m.name} ({m.learning.algorithm}, {m.learning.iterations} trials) on "
              f"{m.vehicle}; run directory {s.run_dir}")
        s.record_provenance(m.source, [(m.vehicle, m.profile)], seed=seed)
        s.record_arena(m.arena)
        with s.arena(m.vehicle, m.profile, m.arena, seed, start=m.start) as arena_link:
            runner = MissionRunner(m, arena_link, flightlog=s.flog)
            try:
                result = runner.run()
            except KeyboardInterrupt:
                print("gcs fly: interrupted: landing", file=sys.stderr)
                _land_quietly(runner)
                return 130
            except InvalidTrialError as exc:
                print(f"gcs fly: mission stopped: {exc}; landing", file=sys.stderr)
                s.flog.event(arena_link.now(), f"invalid trial: {exc}", level="error")
                _land_quietly(runner)
                return 3
            except ArenaLostError as exc:
                print(f"gcs fly: arena lost: {exc}", file=sys.stderr)
                s.flog.event(arena_link.now(), f"arena lost: {exc}", level="error")
                _land_after_loss(arena_link, exc.who)
                return 1
            except MissionAbortedError as exc:
                print(f"gcs fly: mission aborted: {exc}; landing", file=sys.stderr)
                s.flog.event(arena_link.now(), f"aborted: {exc}", level="error")
                _land_quietly(runner)
                return 1
        print(f"gcs fly: e_pos per trial [cm]: "
              f"{', '.join(f'{100 * e:.2f}' for e in result.e_pos)}")
    text, report = review(s.log_path)
    print(text)
    print(f"gcs fly: report {report}, log {s.log_path}")
    return 0


def _land_quietly(runner) -> None:
    from gcs.process import ArenaLostError
    from gcs.runner import MissionAbortedError

    try:
        runner.land()
    except (MissionAbortedError, ArenaLostError, KeyboardInterrupt):
        pass


LOSS_LAND_WALL = 20.0  # s of wall the landing after a lost process may take
# s of sim time for the FCU's vision-loss landing from 2 m: EKF2_NOAID_TOUT 1 s, the
# descent at MPC_LAND_SPEED ~0.7 m/s, the land detector and the auto-disarm
FAILSAFE_LAND_SIM = 8.0


def _land_after_loss(link, who: str, wall: float = LOSS_LAND_WALL) -> None:
    """Land through what is left after ``who`` died, bounded in wall time: the FCC if it
    lives (a mocap loss: LAND; the FCU would also descend on its own when the vision
    stops), else the FCU's own failsafes (the FCC died: offboard and vision lost -> land),
    watched on the truth's flags until disarmed on the ground. With fcu-sim gone there is
    nothing to land."""
    from learnfly import commands as cmds

    if who == "fcu_sim":
        print("gcs: fcu-sim is gone with the simulated vehicle: nothing to land",
              file=sys.stderr)
        return
    if who != "fcc":
        link.command(cmds.Land())
    how = "the FCU's failsafe" if who == "fcc" else "the FCC (LAND)"
    end = time.monotonic() + wall
    while time.monotonic() < end:
        if link.node.clock.silent_for() > 1.0:  # the Zenoh hub died with the mocap
            blind = min(wall, FAILSAFE_LAND_SIM / link.node.speed)
            print(f"gcs: no truth (the Zenoh hub is gone): the FCU lands on its vision-loss "
                  f"failsafe; stopping the arena in {blind:.1f} s", file=sys.stderr)
            time.sleep(blind)  # nothing to observe: give the failsafe its sim time
            return
        if link.node.truth_flags & 3 == 1:  # on the ground (bit 0), disarmed (bit 1)
            print(f"gcs: landed through {how} at sim {link.now():.2f} s", file=sys.stderr)
            return
        time.sleep(0.1)
    print(f"gcs: not on the ground {wall:g} s after {who} died (through {how}); "
          "stopping the arena", file=sys.stderr)


def transfer(mission_file: str, link: LinkOptions, seed: int | None = None,
             out: str | None = None) -> int:
    """``gcs transfer``: the two-drone transfer mission (thesis §10.4), one arena per phase
    (the source's seed, then ``seed + 1`` for every target case)."""
    from gcs.process import ArenaLostError
    from gcs.runner import MissionAbortedError
    from gcs.transfer_mission import load_transfer_mission
    from gcs.transfer_review import review_transfer
    from gcs.transfer_runner import TransferRunner

    tm = _load(load_transfer_mission, mission_file, "gcs transfer")
    if tm is None:
        return 2
    seed = tm.seed if seed is None else seed
    with Session(tm.name, tm.log_dir, out, link, _info(tm.name, tm.source_file, seed, link),
                 _say("gcs transfer")) as s:
        print(f"gcs transfer: {tm.name}: {tm.source.vehicle} ({tm.source.controller}) -> "
              f"{tm.target.vehicle} ({tm.target.controller}), {link.kind}; run directory "
              f"{s.run_dir}")
        s.record_provenance(tm.source_file, [(tm.source.vehicle, tm.source.profile),
                                             (tm.target.vehicle, tm.target.profile)],
                            seed=seed)

        def open_arena(case: str, m: Mission, phase_seed: int, flog):
            return s.arena(m.vehicle, m.profile, m.arena, phase_seed, flog, sub=case)

        try:
            run = TransferRunner(tm, open_arena, flightlog=s.flog, seed=seed).run()
        except (MissionAbortedError, ArenaLostError) as exc:
            print(f"gcs transfer: mission aborted: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("gcs transfer: interrupted", file=sys.stderr)
            return 130
    where = "in-process arena (sim time)" if link.kind == "inprocess" else \
        f"three processes over Zenoh (--speed {link.speed:g})"
    text, report = review_transfer(s.log_path, where=where)
    print(text)
    for case in run.targets:
        if case != "no_tl" and "no_tl" in run.targets:
            print(f"gcs transfer: first target trial with {case} map = "
                  f"{100 * run.ratio(case):.1f} % of the one without transfer")
    print(f"gcs transfer: report {report}, log {s.log_path}")
    return 0


def up(vehicle: str, profile: str | None, arena_name: str, link: LinkOptions,
       seed: int = 0, live: int | None = None) -> int:
    """``gcs up``: spawn the arena for ``vehicle`` and log it until Ctrl-C (``live``: and
    serve the log on that Foxglove WebSocket port)."""
    from dataclasses import replace

    from gcs.arena import load_arena
    from gcs.process import ArenaLostError

    arena = load_arena(arena_name)
    link = replace(link, kind="spawn")
    info = {"vehicle": vehicle, "speed": link.speed}
    try:
        s = Session(f"up-{vehicle}", "runs", None, link, info, _say("gcs up"),
                    live=live).__enter__()
    except ConfigError as exc:
        print(f"gcs up: {exc}", file=sys.stderr)
        return 2
    with s:
        s.record_provenance(arena.source, [(vehicle, profile)], seed=seed)
        s.record_arena(arena)
        with s.arena(vehicle, profile, arena, seed) as arena_link:
            node = arena_link.node
            ports = arena_link.launcher.mavlink_ports()
            gcs = "off" if ports["gcs"] is None else f"udp {ports['gcs']}"
            print(f"gcs up: {vehicle} in {arena.name}; logs and MCAP in {s.run_dir}. MAVLink: "
                  f"GCS link on {gcs} (QGroundControl, MAVProxy); API link on udp "
                  f"{ports['api']}, free for your MAVSDK script (udpin://127.0.0.1:"
                  f"{ports['api']}); the FCC is on udp {ports['fcc']}. Ctrl-C stops.")
            lockstep = getattr(arena_link, "clock", None) is not None
            next_line = 0.0
            try:
                while True:
                    arena_link.launcher.check()
                    if lockstep:  # paced: 0.1 s of wall at a time, --speed x as much sim time
                        w0 = time.monotonic()
                        arena_link.advance(0.1 * link.speed)
                        time.sleep(max(0.0, 0.1 - (time.monotonic() - w0)))
                        if time.monotonic() < next_line:
                            continue
                        next_line = time.monotonic() + 1.0
                    t = arena_link.now()
                    if math.isfinite(t):
                        st = node.status
                        print(f"\r[{t:8.2f} s] {st.get('fcu_mode', '?'):10s} "
                              f"armed={st.get('armed')} in_air={st.get('in_air')} "
                              f"fcc={st.get('state')}", end="", flush=True)
                    if not lockstep:
                        time.sleep(1.0)
            except KeyboardInterrupt:
                print("\ngcs up: stopping")
            except ArenaLostError as exc:
                print(f"\ngcs up: arena lost: {exc}", file=sys.stderr)
                _land_after_loss(arena_link, exc.who)
                return 1
    return 0


__all__ = ["Session", "fly", "run_dir_for", "transfer", "up"]

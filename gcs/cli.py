"""``gcs`` -- the ground station's command line.

    gcs fly MISSION.yaml [--spawn | --inprocess] [--speed K] [--seed S] [--out DIR]
    gcs up --vehicle antx [--speed K] [--seed S]        # start the arena, fly by hand
    gcs mocap [--arena flyart] [--listen tcp/127.0.0.1:7447]   # the cameras + Zenoh hub
    gcs learn RUN.mcap                                  # redo the learning from the log
    gcs review RUN.mcap                                 # Table 9.4, plots, report.md

``fly`` runs a learning mission: without ``--spawn`` it expects ``gcs mocap``, ``fcu-sim``
and ``fcc`` already running (started by hand, see the README); ``--spawn`` starts them,
each with its log in the run directory; ``--inprocess`` flies every core in this process on sim time
(fast, deterministic). Ctrl-C lands and keeps the log. A mission file that does not
validate is refused before anything flies, with exit code 2.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

from learnfly.config import ConfigError

log = logging.getLogger("gcs")


def _fly(args: argparse.Namespace) -> int:
    from gcs.flightlog import FlightLog
    from gcs.mission import load_mission
    from gcs.process import run_dir_for
    from gcs.review import review
    from gcs.runner import MissionAbortedError, MissionRunner

    try:
        mission = load_mission(args.mission)
    except ConfigError as exc:
        print(f"gcs fly: mission refused: {exc}", file=sys.stderr)
        return 2
    seed = mission.seed if args.seed is None else args.seed
    run_dir = Path(args.out) if args.out else run_dir_for(mission.log_dir, mission.name)
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"gcs fly: {mission.name} ({mission.learning.algorithm}, "
          f"{mission.learning.iterations} trials) on {mission.vehicle}; run directory "
          f"{run_dir}")
    flog = FlightLog(run_dir, run_info={"mission": mission.name, "source": mission.source,
                                        "seed": seed, "speed": args.speed,
                                        "mode": "inprocess" if args.inprocess else "processes"})
    flog.open()
    launcher = node = None
    try:
        if args.inprocess:
            link = _inprocess_link(mission, seed, flog)
        else:
            link, node, launcher = _process_link(mission, seed, args, flog, run_dir)
        runner = MissionRunner(mission, link, flightlog=flog)
        try:
            result = runner.run()
        except KeyboardInterrupt:
            print("gcs fly: interrupted: landing", file=sys.stderr)
            runner.land()
            return 130
        except MissionAbortedError as exc:
            print(f"gcs fly: mission aborted: {exc}; landing", file=sys.stderr)
            flog.event(link.now(), f"aborted: {exc}", level="error")
            try:
                runner.land()
            except MissionAbortedError:
                pass
            return 1
        print(f"gcs fly: e_pos per trial [cm]: "
              f"{', '.join(f'{100 * e:.2f}' for e in result.e_pos)}")
    finally:
        if node is not None:
            node.close()
        if launcher is not None:
            launcher.stop()
        flog.close()
    text, report = review(run_dir / "run.mcap")
    print(text)
    print(f"gcs fly: report {report}, log {run_dir / 'run.mcap'}")
    return 0


def _inprocess_link(mission, seed: int, flog):
    from gcs.inprocess import InProcessArena
    from gcs.runner import InProcessLink

    arena = InProcessArena(mission.vehicle, mission.arena, seed=seed, profile=mission.profile)
    veh = mission.vehicle

    def record(sim, t: float) -> None:
        tr = sim.truth
        flog.log_truth(veh, t, tr.position, tr.quaternion, tr.velocity, tr.rates)

    arena.sim.add_task(1.0 / 250, record, "log-truth")
    sent_before = [-math.inf]

    def record_fcc(sim, t: float) -> None:
        flog.log_status(veh, t, arena.fcc.status())
        for s in arena.fcc.sent:
            if s.t > sent_before[0]:
                flog.log_setpoint(veh, s)
        if arena.fcc.sent:
            sent_before[0] = arena.fcc.sent[-1].t

    arena.sim.add_task(0.05, record_fcc, "log-fcc")
    n_frames = [0]

    def record_mocap(sim, t: float) -> None:
        for f in arena.frames[n_frames[0]:]:
            flog.log_mocap(f.body, f.capture_time, f.position, f.quaternion, f.tracking_valid)
        n_frames[0] = len(arena.frames)

    arena.sim.add_task(0.01, record_mocap, "log-mocap")
    arena.run(1.0)
    return InProcessLink(arena)


def _process_link(mission, seed: int, args, flog, run_dir: Path):
    from gcs.launcher import Launcher
    from gcs.process import GcsNode, ZenohLink

    zenoh = f"tcp/127.0.0.1:{args.zenoh_port}"
    launcher = None
    if args.spawn:
        launcher = Launcher(run_dir, mission.vehicle, mission.profile, args.speed, seed,
                            args.instance, zenoh=zenoh, fcu_extra=args.fcu_arg,
                            arena=mission.arena.source).start()
    try:
        node = GcsNode(mission.arena, mission.vehicle, speed=args.speed, flightlog=flog,
                       connect=[zenoh]).start()
    except Exception:
        if launcher is not None:
            launcher.stop()
        raise
    wait = 60.0
    print(f"gcs fly: waiting for the vehicle (world truth and FCC status, up to {wait:.0f} s)")
    t0 = time.monotonic()
    while not node.wait_for_vehicle(1.0):
        if launcher is not None:
            launcher.check()
        if time.monotonic() - t0 > wait:
            raise SystemExit("gcs fly: no world truth or FCC status: are gcs mocap, fcu-sim "
                             "and fcc running (or use --spawn)?")
    link = ZenohLink(node)
    link.advance(1.0)  # mocap flows, the FCU's estimator converges on the vision
    return link, node, launcher


def _up(args: argparse.Namespace) -> int:
    from gcs.arena import load_arena
    from gcs.flightlog import FlightLog
    from gcs.launcher import Launcher
    from gcs.process import GcsNode, run_dir_for

    arena = load_arena(args.arena)
    run_dir = run_dir_for("runs", f"up-{args.vehicle}")
    flog = FlightLog(run_dir, run_info={"vehicle": args.vehicle, "speed": args.speed}).open()
    zenoh = f"tcp/127.0.0.1:{args.zenoh_port}"
    launcher = Launcher(run_dir, args.vehicle, args.profile, args.speed, args.seed,
                        args.instance, zenoh=zenoh, fcu_extra=args.fcu_arg,
                        arena=arena.source).start()
    node = GcsNode(arena, args.vehicle, speed=args.speed, flightlog=flog,
                   connect=[zenoh]).start()
    print(f"gcs up: {args.vehicle} in {arena.name}; logs and MCAP in {run_dir}. MAVLink GCS "
          f"link on udp 14550 (QGroundControl, MAVProxy). Ctrl-C stops.")
    try:
        while True:
            launcher.check()
            t = node.clock.now()
            if math.isfinite(t):
                st = node.status
                print(f"\r[{t:8.2f} s] {st.get('fcu_mode', '?'):10s} armed={st.get('armed')} "
                      f"in_air={st.get('in_air')} fcc={st.get('state')}", end="", flush=True)
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\ngcs up: stopping")
    finally:
        node.close()
        launcher.stop()
        flog.close()
    return 0


def _mocap(args: argparse.Namespace) -> int:
    from gcs.mocap_process import main as mocap_main

    return mocap_main(args.rest)


def _learn(args: argparse.Namespace) -> int:
    from gcs.flightlog import LogError
    from gcs.learn import relearn

    try:
        rows = relearn(args.log)
    except LogError as exc:
        print(f"gcs learn: {exc}", file=sys.stderr)
        return 2
    for r in rows:
        print(f"j = {r.j}: recomputed U_{r.j + 1} from the log; max |difference| to the flown "
              f"set-points = {r.max_abs_diff:.3e} m")
    return 0 if all(r.max_abs_diff < 1e-9 for r in rows) else 1


def _review(args: argparse.Namespace) -> int:
    from gcs.flightlog import LogError
    from gcs.review import review

    try:
        text, report = review(args.log, args.out)
    except LogError as exc:
        print(f"gcs review: {exc}", file=sys.stderr)
        return 2
    print(text)
    print(f"report: {report}")
    return 0


def _transfer(args: argparse.Namespace) -> int:
    """``gcs transfer MISSION``: the two-drone transfer mission (thesis §10.4), in-process."""
    from gcs.flightlog import FlightLog
    from gcs.process import run_dir_for
    from gcs.runner import MissionAbortedError
    from gcs.transfer_mission import load_transfer_mission
    from gcs.transfer_runner import TransferRunner, review_transfer

    try:
        tm = load_transfer_mission(args.mission)
    except ConfigError as exc:
        print(f"gcs transfer: mission refused: {exc}", file=sys.stderr)
        return 2
    seed = tm.seed if args.seed is None else args.seed
    run_dir = Path(args.out) if args.out else run_dir_for(tm.log_dir, tm.name)
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"gcs transfer: {tm.name}: {tm.source.vehicle} ({tm.source.controller}) -> "
          f"{tm.target.vehicle} ({tm.target.controller}), in-process; run directory {run_dir}")
    flog = FlightLog(run_dir, run_info={"mission": tm.name, "source": tm.source_file,
                                        "seed": seed, "mode": "inprocess"}).open()
    try:
        run = TransferRunner(tm, flightlog=flog, seed=seed).run()
    except MissionAbortedError as exc:
        print(f"gcs transfer: mission aborted: {exc}", file=sys.stderr)
        return 1
    finally:
        flog.close()
    text, report = review_transfer(run_dir / "run.mcap")
    print(text)
    for case in run.targets:
        if case != "no_tl" and "no_tl" in run.targets:
            print(f"gcs transfer: first target trial with {case} map = "
                  f"{100 * run.ratio(case):.1f} % of the one without transfer")
    print(f"gcs transfer: report {report}, log {run_dir / 'run.mcap'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log-level", default="WARNING",
                   choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    sub = p.add_subparsers(dest="command", required=True)
    fly = sub.add_parser("fly", help="run a learning mission")
    fly.add_argument("mission", help="mission file, e.g. missions/eight_antx_silc.yaml")
    mode = fly.add_mutually_exclusive_group()
    mode.add_argument("--spawn", action="store_true", help="start fcu-sim and fcc too")
    mode.add_argument("--inprocess", action="store_true",
                      help="fly every core in this process (no transports)")
    fly.add_argument("--speed", type=float, default=1.0, help="sim time / wall time")
    fly.add_argument("--seed", type=int, default=None, help="override the mission's seed")
    fly.add_argument("--instance", type=int, default=0, help="fcu-sim instance (ports)")
    fly.add_argument("--zenoh-port", type=int, default=7447,
                     help="the GCS listens on tcp/127.0.0.1:PORT; fcu-sim and fcc connect")
    fly.add_argument("--fcu-arg", action="append", default=[], metavar="ARG",
                     help="extra fcu-sim argument with --spawn, e.g. --fcu-arg=--gcs-port=14551")
    fly.add_argument("--out", default=None, help="run directory (default runs/<mission>-<time>)")
    fly.set_defaults(fn=_fly)
    up = sub.add_parser("up", help="start fcu-sim, fcc and the GCS node for manual flights")
    up.add_argument("--vehicle", default="antx")
    up.add_argument("--profile", default=None)
    up.add_argument("--arena", default="flyart")
    up.add_argument("--speed", type=float, default=1.0)
    up.add_argument("--seed", type=int, default=0)
    up.add_argument("--instance", type=int, default=0)
    up.add_argument("--zenoh-port", type=int, default=7447)
    up.add_argument("--fcu-arg", action="append", default=[], metavar="ARG",
                    help="extra fcu-sim argument, e.g. --fcu-arg=--param=MPC_XY_P=1.2")
    up.set_defaults(fn=_up)
    mocap = sub.add_parser("mocap", help="run the arena's mocap system and Zenoh hub",
                           add_help=False)
    mocap.add_argument("rest", nargs=argparse.REMAINDER)
    mocap.set_defaults(fn=_mocap)
    learn = sub.add_parser("learn", help="recompute the next set-points from a run log")
    learn.add_argument("log", help="RUN.mcap")
    learn.set_defaults(fn=_learn)
    rv = sub.add_parser("review", help="Table 9.4, plots and report.md from a run log")
    rv.add_argument("log", help="RUN.mcap")
    rv.add_argument("--out", default=None, help="where to write plots and report")
    rv.set_defaults(fn=_review)
    tr = sub.add_parser("transfer", help="two-drone transfer mission (thesis §10.4)")
    tr.add_argument("mission", help="e.g. missions/transfer_antx_to_adam0.yaml")
    tr.add_argument("--out", default=None, help="run directory (default runs/<mission>-<time>)")
    tr.add_argument("--seed", type=int, default=None, help="override the mission's seed")
    tr.set_defaults(fn=_transfer)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["mocap"]:  # its own parser (and its own --help)
        from gcs.mocap_process import main as mocap_main

        return mocap_main(argv[1:])
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    if getattr(args, "speed", 1.0) <= 0:
        print("gcs: --speed must be > 0", file=sys.stderr)
        return 2
    return args.fn(args)


if __name__ == "__main__":
    raise SystemExit(main())

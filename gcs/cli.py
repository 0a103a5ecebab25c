"""``gcs`` -- the ground station's command line.

    gcs fly MISSION.yaml [--spawn | --inprocess] [--speed K] [--seed S] [--out DIR]
            [--live [PORT]]                             # and a live Foxglove view
    gcs transfer MISSION.yaml [--inprocess | --spawn] [--speed K] [--seed S] [--out DIR]
    gcs up --vehicle antx [--speed K] [--seed S] [--live [PORT]]  # the arena, by hand
    gcs fly MISSION.yaml --lockstep --zenoh tcp/ADDR:7447 --allow-remote --secret FILE
                                                        # the arena on several hosts
    gcs fleet FLEET.yaml [--seed S] [--out DIR]        # several vehicles at once, lockstep
    gcs mocap [--arena flyart] [--listen tcp/127.0.0.1:7447]   # the cameras + Zenoh hub
    gcs learn RUN.mcap                                  # redo the learning from the log
    gcs review RUN.mcap                                 # Table 9.4, plots, report.md
    gcs sweep MISSION.yaml [--workers N | --scheduler ADDR]   # Monte Carlo (gcs.sweep)

``fly`` runs a learning mission: without ``--spawn`` it expects ``gcs mocap``, ``fcu-sim``
and ``fcc`` already running (started by hand, see the README); ``--spawn`` starts them,
each with its log in the run directory; ``--inprocess`` flies every core in this process
on sim time (fast, deterministic). ``transfer`` flies the two-drone transfer mission
(thesis §10.4), one arena per phase, in-process by default or with ``--spawn``. Ctrl-C
lands and keeps the log. A mission file that does not validate is refused before anything
flies, with exit code 2. The set-up and teardown live in :mod:`gcs.session`.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

from learnfly.transport import add_remote_option

log = logging.getLogger("gcs")


def _link(args: argparse.Namespace, default: str = "attach", lockstep_default: bool = True):
    from gcs.links import LinkOptions

    kind = "spawn" if getattr(args, "spawn", False) else \
        "inprocess" if getattr(args, "inprocess", False) else default
    if getattr(args, "secret", None):  # the arena secret (issue 15): the GCS node and a
        from learnfly.arena_secret import ENV  # spawned arena read it from the environment

        os.environ[ENV] = args.secret
    return LinkOptions(kind=kind, speed=getattr(args, "speed", 1.0),
                       instance=getattr(args, "instance", 0),
                       zenoh_port=getattr(args, "zenoh_port", 7447),
                       zenoh_endpoint=getattr(args, "zenoh", None),
                       allow_remote=getattr(args, "allow_remote", False),
                       api_port=getattr(args, "api_port", None),
                       fcu_extra=tuple(getattr(args, "fcu_arg", ())),
                       lockstep=kind != "inprocess" and _lockstep(args, kind, lockstep_default))


LOCKSTEP_BY_DEFAULT = ("spawn",)  # link kinds that run in lockstep unless --free-run


def _lockstep(args: argparse.Namespace, kind: str, by_default: bool = True) -> bool:
    if getattr(args, "lockstep", False):
        return True
    return by_default and kind in LOCKSTEP_BY_DEFAULT and not getattr(args, "free_run", False)


def _fly(args: argparse.Namespace) -> int:
    from gcs import session

    return session.fly(args.mission, _link(args), seed=args.seed, out=args.out,
                       live=args.live)


def _fleet(args: argparse.Namespace) -> int:
    from gcs.fleet import fly_fleet

    return fly_fleet(args.mission, _link(args, "spawn"), seed=args.seed, out=args.out,
                     ports=args.vehicle_ports or None)


def _up(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from gcs import session

    # by hand, QGroundControl and MAVProxy expect real time: free-running unless --lockstep;
    # the FCC on fcu-sim's onboard link, so that the API link is free for a MAVSDK script
    fcc = args.fcc_port if args.fcc_port is not None else 14030 + args.instance
    link = replace(_link(args, "spawn", lockstep_default=False), fcc_port=fcc)
    return session.up(args.vehicle, args.profile, args.arena, link, args.seed, live=args.live)


def _mocap(args: argparse.Namespace) -> int:
    from gcs.mocap_process import main as mocap_main

    return mocap_main(args.rest)


def _learn(args: argparse.Namespace) -> int:
    from gcs.flightlog import LogError
    from gcs.learn import relearn, truncation_note

    try:
        rows, note = relearn(args.log), truncation_note(args.log)
    except LogError as exc:
        print(f"gcs learn: {exc}", file=sys.stderr)
        return 2
    if note:
        print(f"gcs learn: warning: {note}", file=sys.stderr)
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
    """``gcs transfer MISSION``: the two-drone transfer mission (thesis §10.4)."""
    from gcs import session

    return session.transfer(args.mission, _link(args, "inprocess"), seed=args.seed,
                            out=args.out)


def _link_arguments(p: argparse.ArgumentParser, inprocess_help: str) -> None:
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--spawn", action="store_true",
                      help="start gcs mocap, fcu-sim and fcc (per phase) and fly over Zenoh")
    mode.add_argument("--inprocess", action="store_true", help=inprocess_help)
    p.add_argument("--speed", type=float, default=1.0,
                   help="sim time / wall time when free-running (lockstep runs as fast as "
                        "the CPUs allow)")
    _clock_arguments(p)
    p.add_argument("--instance", type=int, default=0, help="fcu-sim instance (ports)")
    p.add_argument("--zenoh-port", type=int, default=7447,
                   help="the hub (gcs mocap) listens on tcp/127.0.0.1:PORT; fcu-sim, fcc and "
                        "the GCS connect (default 7447)")
    _remote_arguments(p)
    p.add_argument("--api-port", type=int, default=None, metavar="PORT",
                   help="with --spawn: the MAVLink API link's UDP port (fcu-sim sends there, "
                        "the FCC listens; default 14540 + instance)")
    p.add_argument("--fcu-arg", action="append", default=[], metavar="ARG",
                   help="extra fcu-sim argument with --spawn, e.g. --fcu-arg=--gcs-port=14551")
    p.add_argument("--secret", default=None, metavar="FILE",
                   help="the arena secret file (default $LEARNFLY_ARENA_SECRET; --spawn "
                        "without either writes a fresh one into the run directory)")


def _remote_arguments(p: argparse.ArgumentParser) -> None:
    """``--zenoh ENDPOINT`` and ``--allow-remote`` (the arena on several hosts)."""
    p.add_argument("--zenoh", default=None, metavar="ENDPOINT", type=_endpoint,
                   help="the hub's Zenoh endpoint, e.g. tcp/10.0.0.1:7447 (default "
                        "tcp/127.0.0.1:--zenoh-port; docs/multi-host.md)")
    add_remote_option(p)


def _endpoint(text: str) -> str:
    from learnfly.transport import TransportError, check_endpoint

    try:
        return check_endpoint(text, allow_remote=True)  # loopback or not: judged in _link
    except TransportError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _clock_arguments(p: argparse.ArgumentParser) -> None:
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--lockstep", action="store_true",
                       help="one sim clock for the arena's processes (the default with "
                            "--spawn): results do not depend on the host's load")
    clock.add_argument("--free-run", action="store_true",
                       help="processes on their own wall clocks at --speed (by hand with "
                            "QGroundControl or MAVProxy); trial health marks what load spoils")


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port (0..65535; 0 = any)")
    return port


def _vehicle_ports(text: str) -> tuple[int, int, int, int]:
    try:
        ports = tuple(int(x) for x in text.split(","))
    except ValueError:
        ports = ()
    if len(ports) != 4 or not all(0 < p < 65536 for p in ports):
        raise argparse.ArgumentTypeError(f"{text!r}: expected four UDP ports "
                                         "API,API_BIND,GCS,GCS_BIND")
    return ports


def _live_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--live", nargs="?", const=8765, default=None, type=_port, metavar="PORT",
                   help="serve the log live to Foxglove over WebSocket on 127.0.0.1:PORT "
                        "(default 8765; layout in layouts/learnfly.json)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log-level", default="WARNING",
                   choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    sub = p.add_subparsers(dest="command", required=True)
    fly = sub.add_parser("fly", help="run a learning mission")
    fly.add_argument("mission", help="mission file, e.g. missions/eight_antx_silc.yaml")
    fly.add_argument("--seed", type=int, default=None, help="override the mission's seed")
    fly.add_argument("--out", default=None, help="run directory (default runs/<mission>-<time>)")
    _link_arguments(fly, "fly every core in this process (no transports)")
    _live_argument(fly)
    fly.set_defaults(fn=_fly)
    up = sub.add_parser("up", help="start fcu-sim, fcc and the GCS node for manual flights")
    up.add_argument("--vehicle", default="antx", help="vehicle file (learnfly/vehicles)")
    up.add_argument("--profile", default=None, help="profile of the vehicle file")
    up.add_argument("--arena", default="flyart", help="arena file (gcs/arenas) or path")
    up.add_argument("--speed", type=float, default=1.0, help="sim time / wall time")
    _clock_arguments(up)
    up.add_argument("--seed", type=int, default=0, help="seed of every noise source")
    up.add_argument("--instance", type=int, default=0, help="fcu-sim instance (ports, "
                    "system id 1 + instance)")
    up.add_argument("--zenoh-port", type=int, default=7447,
                    help="the hub (gcs mocap) listens on tcp/127.0.0.1:PORT (default 7447)")
    _remote_arguments(up)
    up.add_argument("--api-port", type=int, default=None, metavar="PORT",
                    help="the MAVLink API link's UDP port, free for your MAVSDK script "
                         "(default 14540 + instance)")
    up.add_argument("--fcc-port", type=int, default=None, metavar="PORT",
                    help="where the FCC listens: fcu-sim's onboard link (default 14030 + "
                         "instance, PX4 SITL's onboard link; it binds 14280 + instance)")
    up.add_argument("--fcu-arg", action="append", default=[], metavar="ARG",
                    help="extra fcu-sim argument, e.g. --fcu-arg=--param=MPC_XY_P=1.2")
    up.add_argument("--secret", default=None, metavar="FILE",
                    help="the arena secret file (default: $LEARNFLY_ARENA_SECRET, else a "
                         "fresh one in the run directory)")
    _live_argument(up)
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
    _link_arguments(tr, "fly every phase in this process (the default)")
    tr.set_defaults(fn=_transfer)
    fl = sub.add_parser("fleet", help="several vehicles learning at once in one lockstep "
                        "arena (spawns every process)")
    fl.add_argument("mission", help="fleet file, e.g. missions/fleet_antx_adam0.yaml")
    fl.add_argument("--out", default=None, help="run directory (default runs/<mission>-<time>)")
    fl.add_argument("--seed", type=int, default=None, help="override the fleet's seed (member "
                    "i flies with seed + i)")
    fl.add_argument("--instance", type=int, default=0, help="fcu-sim instance of the first "
                    "vehicle (the others follow: ports and system ids)")
    fl.add_argument("--zenoh-port", type=int, default=7447,
                    help="the hub (gcs mocap) listens on tcp/127.0.0.1:PORT (default 7447)")
    _remote_arguments(fl)
    fl.add_argument("--api-port", type=int, default=None, metavar="PORT",
                    help="the first vehicle's MAVLink API port (the others: PORT + i; default "
                         "14540 + instance)")
    fl.add_argument("--fcu-arg", action="append", default=[], metavar="ARG",
                    help="extra fcu-sim argument for every vehicle")
    fl.add_argument("--vehicle-ports", action="append", default=[], type=_vehicle_ports,
                    metavar="API,API_BIND,GCS,GCS_BIND",
                    help="one per member, in order: its MAVLink API port (the FCC listens), "
                         "API bind port, GCS-link destination and bind ports (default: from "
                         "--instance)")
    fl.set_defaults(fn=_fleet)
    from gcs import sweep

    sw = sub.add_parser("sweep", help="Monte Carlo of a learning mission over perturbed "
                                      "vehicles (in-process)")
    sweep.add_arguments(sw)
    sw.set_defaults(fn=sweep.command)
    return p


def _remote_refusal(args: argparse.Namespace) -> str | None:
    """Why ``--zenoh`` / ``--allow-remote`` cannot be used as given (None: they can): an
    endpoint off loopback needs ``--allow-remote``, and that needs the arena secret (given,
    in ``$LEARNFLY_ARENA_SECRET``, or written into the run directory by ``--spawn``/``up``)."""
    from learnfly.arena_secret import ArenaSecretError, resolve
    from learnfly.transport import TransportError, check_endpoint, check_remote

    allow = getattr(args, "allow_remote", False)
    try:
        if getattr(args, "zenoh", None):
            check_endpoint(args.zenoh, allow)
        spawns = args.command in ("up", "fleet") or getattr(args, "spawn", False)
        secret = resolve(getattr(args, "secret", None))
        if not spawns:  # a spawned arena always has a secret (gcs.links, arena_secret.for_run)
            check_remote(allow, secret)
    except (TransportError, ArenaSecretError) as exc:
        return str(exc)
    return None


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
    refused = _remote_refusal(args)
    if refused:
        print(f"gcs {args.command}: {refused}", file=sys.stderr)
        return 2
    try:
        return args.fn(args)
    except KeyboardInterrupt:  # the session has torn everything down and closed the log
        print("gcs: interrupted", file=sys.stderr)
        return 130
    except RuntimeError as exc:  # the arena did not start (a child died, nothing answers)
        from gcs.process import ArenaLostError

        if not isinstance(exc, ArenaLostError):
            raise
        print(f"gcs: the arena did not start or was lost: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())

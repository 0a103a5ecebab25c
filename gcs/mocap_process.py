"""``gcs mocap`` -- the arena's motion-capture system as its own process (the thesis' Motive
PC, Appendix A), and the arena's Zenoh hub.

It listens on the arena's Zenoh endpoint (the other processes connect to it), subscribes
to each tracked vehicle's world truth, runs :class:`gcs.mocap.MocapEmulator` on it and
publishes ``learnfly/mocap/<body>/pose`` (free-running, each frame when its camera latency
has elapsed: :mod:`gcs.mocap_timer`). Being separate from the GCS, the cameras keep
streaming to the drones when the ground station dies, as in the arena.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
import time

import numpy as np

from gcs.arena import load_arena
from gcs.mocap import MocapEmulator, TruthSample
from gcs.mocap_timer import CameraTimer
from learnfly import keys
from learnfly import lockstep as ls
from learnfly import messages as msg
from learnfly.arena_secret import ArenaSecretError, add_secret_option, resolve
from learnfly.clock import SimClock
from learnfly.config import ConfigError
from learnfly.supervision import OrphanExit, ParentWatch, add_parent_option
from learnfly.transport import (
    DEFAULT_ENDPOINT,
    TransportError,
    add_remote_option,
    check_remote,
    open_session,
)

log = logging.getLogger("mocap")
TRUTH_MAX_SPEED = 50.0  # sim time / wall time the truth window allows (the runs use <= 10)


class MocapNode:
    """Truth in, poses out, one emulator per tracked body."""

    def __init__(self, arena, listen: list[str], seed: int = 0,
                 vehicles: list[str] | None = None, lockstep: bool = False, secret=None,
                 allow_remote: bool = False):
        self.arena = arena
        self.allow_remote = allow_remote  # endpoints off loopback (needs the secret)
        self.secret = secret  # learnfly.arena_secret.ArenaSecret: authenticated hub
        self.listen = listen
        order = list(arena.bodies.values()) if vehicles is None else list(vehicles)
        bodies = {b: v for v in order for b, w in arena.bodies.items() if w == v}
        # body i draws from seed + i in the order given (a fleet's order)
        self.emulators = {b: MocapEmulator(arena.mocap, [b], seed=seed + i)
                          for i, b in enumerate(bodies)}
        self.vehicle_of = bodies
        self.lockstep = lockstep  # after each truth sample, a done mark (learnfly.lockstep)
        self.truth_seen = False
        # lockstep: one tick ahead when no frame due at t + tick needs the truth at t + tick
        self.ahead = lockstep and arena.mocap.latency >= ls.IO_PERIOD + 1e-9
        self.published = 0
        self.poses = dict.fromkeys(bodies, 0)  # poses published per body (lockstep counts)
        self.truth_wall = time.monotonic()  # wall time of the newest truth sample
        # truth stamps are judged against a clock (issue 15): no speed option here, so the
        # horizon allows up to TRUTH_MAX_SPEED x wall time; none but agreeing stamps start it
        self.clock = SimClock(TRUTH_MAX_SPEED, confirm=3)
        self._lock = threading.Lock()
        # free-running: frames go out when their camera latency has elapsed (issue 14 item 5)
        self.camera = None if lockstep else CameraTimer()

    def start(self) -> MocapNode:
        self.session = open_session(listen=self.listen, secret=self.secret,
                                    allow_remote=self.allow_remote)
        self.pubs = {b: self.session.declare_publisher(keys.mocap_key(b)) for b in self.emulators}
        self.marks = {b: self.session.declare_publisher(ls.mocap_key(b)) for b in self.emulators}
        self.subs = [self.session.declare_subscriber(keys.truth_key(v), self._handler(b))
                     for b, v in self.vehicle_of.items()]
        if self.camera is not None:
            self.camera.start()
        log.info("zenoh hub listening on %s; tracking %s at %g Hz", self.listen,
                 ", ".join(f"{b} ({v})" for b, v in self.vehicle_of.items()),
                 self.arena.mocap.rate_hz)
        return self

    def _handler(self, body: str):
        emu = self.emulators[body]
        pub = self.pubs[body]
        mark = self.marks[body]
        sn = iter(range(1 << 62))  # the source info the FCC's pose guard checks (issue 15)
        try:
            import zenoh

            pub_id = pub.id
            info = lambda: zenoh.SourceInfo(pub_id, next(sn))  # noqa: E731
        except Exception:  # noqa: BLE001 - an unstable Zenoh API: poses without source info
            info = lambda: None  # noqa: E731

        def publish(t: float) -> None:
            with self._lock:
                frames = emu.poll(t)
            for f in frames:
                pub.put(msg.encode_mocap(f.capture_time, f.position, f.quaternion,
                                         f.tracking_valid), source_info=info())
                self.published += 1
                self.poses[body] += 1
            if self.lockstep:
                mark.put(ls.encode_mark(t, poses=self.poses[body]))

        if self.camera is not None:
            self.camera.add(body, emu.period, self.arena.mocap.latency, publish)

        def on_truth(sample) -> None:
            m = msg.receive(sample, msg.decode_truth, f"truth ({body})", log,
                            now=self.clock.window_refs)
            if m is None:
                return
            t = m["t"]
            self.clock.observe(t)
            self.truth_wall = time.monotonic()
            with self._lock:
                emu.on_truth(body, TruthSample(t, np.array(m["position"]),
                                               np.array(m["quaternion"])))
            if self.camera is not None:  # free-running: the camera timer's order
                self.camera.on_truth(body, t)
            elif not self.ahead or not self.truth_seen:
                publish(t)
            if self.ahead:
                # the frames due at the next tick were all exposed before this truth (the
                # camera latency is longer than a tick): publish them now, off the
                # critical path of the next tick
                publish(t + ls.IO_PERIOD)
            self.truth_seen = True
        return on_truth

    def announce(self) -> None:
        """Lockstep: the cameras are ready (a mark at t = -1 until the first truth)."""
        if self.lockstep and not self.truth_seen:
            for mark in self.marks.values():
                mark.put(ls.encode_mark(-1.0, poses=0))

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()
        if self.camera is not None:
            self.camera.close()
        self.session.close()


TRUTH_SILENT_WALL = 3.0  # s of wall without truth: fcu-sim is gone


def truth_silence_limit(lockstep: bool) -> float:
    """Wall s without truth after which an orphaned mocap takes fcu-sim for gone. In
    lockstep the truth pauses by design when the GCS dies: fcu-sim waits
    ``learnfly.lockstep.SILENT_WALL`` s for grants before it runs free, and the cameras must
    still be there when it does (the FCC waits for their marks)."""
    return TRUTH_SILENT_WALL + (ls.SILENT_WALL if lockstep else 0.0)


def _wait_orphan(node: MocapNode, parent: ParentWatch | None, stop: threading.Event) -> None:
    """Run until stopped, or until the spawning gcs is gone and the truth has stopped (the
    cameras stream while the FCC lands the vehicle; fcu-sim exits after the landing)."""
    orphan = OrphanExit()
    while not stop.wait(0.25):
        node.announce()
        if parent is not None and parent.gone():
            if math.isnan(orphan.since):
                log.warning("the gcs that started this mocap (pid %d) is gone: exiting when "
                            "the truth stops", parent.pid)
            silent = time.monotonic() - node.truth_wall > truth_silence_limit(node.lockstep)
            if orphan.update(time.monotonic(), silent):
                log.warning("exiting: the gcs is gone and %s", "the truth stopped" if silent
                            else f"{orphan.max_wall:g} s of wall passed")
                return


def _real_source(a: argparse.Namespace, secret):
    """The hub fed by a real mocap system (gcs.mocap_source)."""
    from gcs.mocap_source import MocapSourceError, RealMocapNode, SourceOptions

    if a.lockstep:
        raise MocapSourceError("--lockstep needs the emulator: a real mocap system runs on "
                               "its own clock")
    opts = SourceOptions.parse(a.source, a.source_opt, a.source_frame, a.source_body)
    return RealMocapNode(opts, a.listen or [DEFAULT_ENDPOINT], secret,
                         allow_remote=a.allow_remote).start()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="gcs mocap", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arena", default="flyart", help="arena file (gcs/arenas) or path")
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                   help=f"Zenoh endpoint to listen on (repeatable; default "
                        f"{DEFAULT_ENDPOINT}; another host's address needs --allow-remote)")
    p.add_argument("--vehicle", action="append", default=None,
                   help="track only these vehicles (default: every body of the arena)")
    p.add_argument("--seed", type=int, default=1, help="seed of the camera noise and dropouts "
                   "(body i draws from seed + i)")
    p.add_argument("--lockstep", action="store_true",
                   help="lockstep with the arena: a done mark after each truth sample's poses "
                        "(docs/contracts.md)")
    p.add_argument("--source", default="emulator", metavar="emulator|motioncapture:TYPE",
                   help="where the poses come from: the camera emulator on fcu-sim's truth "
                        "(default), or a real system through the motioncapture package, "
                        "e.g. motioncapture:optitrack (docs/arena.md)")
    p.add_argument("--source-opt", action="append", default=[], metavar="KEY=VALUE",
                   help="motioncapture connect option, e.g. hostname=10.0.0.2 (repeatable)")
    p.add_argument("--source-frame", default="ned", choices=("ned", "nwu", "enu"),
                   help="the real system's world/body axes: ned/FRD, nwu/FLU or enu/FLU")
    p.add_argument("--source-body", action="append", default=[], metavar="NAME=BODY",
                   help="publish the system's rigid body NAME as arena body BODY")
    add_parent_option(p)
    add_secret_option(p)
    add_remote_option(p)
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    a = p.parse_args(argv)
    try:
        secret = resolve(a.secret)
        check_remote(a.allow_remote, secret)
    except (ArenaSecretError, TransportError) as exc:
        p.error(str(exc))
    logging.basicConfig(level=a.log_level, stream=sys.stderr,
                        format="%(asctime)s mocap %(levelname)s %(message)s")
    try:
        if a.source != "emulator":
            node = _real_source(a, secret)
        else:
            node = MocapNode(load_arena(a.arena), a.listen or [DEFAULT_ENDPOINT], a.seed,
                             a.vehicle, lockstep=a.lockstep, secret=secret,
                             allow_remote=a.allow_remote).start()
    except (ConfigError, TransportError, ArenaSecretError, ValueError) as exc:
        print(f"gcs mocap: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    _wait_orphan(node, None if a.parent_pid is None else ParentWatch(a.parent_pid), stop)
    log.info("stopping; %d poses published", node.published)
    node.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

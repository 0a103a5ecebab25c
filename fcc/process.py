"""``fcc`` -- the companion computer process: MAVSDK to the FCU, Zenoh to the GCS.

    fcc --vehicle antx [--fcu udpin://127.0.0.1:14540] [--zenoh-connect tcp/127.0.0.1:7447]
        [--body antx] [--speed 1]

A thin shell around :class:`fcc.core.FccCore`: it subscribes to its body's mocap poses and
to the GCS commands, reads the FCU telemetry through MAVSDK, calls ``core.step`` at
250 Hz of wall time and hands the actions to :class:`fcc.mavsdk_executor.MavsdkExecutor`.
A mocap pose wakes the loop (issue 14 item 5: no wait for its next pass), which forwards
it at once. It publishes its status and every set-point it sent.

Its clock is sim time (:class:`learnfly.clock.SimClock`): the newest of the mocap capture
times and the FCU's own telemetry stamps (ATTITUDE / ATTITUDE_QUATERNION ``time_boot_ms``),
plus the wall time since, times ``--speed``. With both, a mocap dropout does not stop the
clock, the set-point stream or the GCS watchdog.

MAVSDK covers everything the FCC needs on wall time. With ``--lockstep`` the shell is
:class:`fcc.lockstep_shell.LockstepFcc` instead: plain MAVLink (pymavlink) with the messages
MAVSDK would send, one core step per fcu-sim tick (docs/contracts.md, "Lockstep").
"""

from __future__ import annotations

import argparse
import logging
import math
import queue
import signal
import sys
import threading
import time
from urllib.parse import urlparse

import numpy as np

from fcc.actions import SETPOINTS
from fcc.controllers import NAMES as CONTROLLERS
from fcc.controllers import VehicleModel
from fcc.core import FccConfig, FccCore, Geofence
from fcc.mavsdk_executor import MavsdkExecutor, fcu_time, read_fcu
from learnfly import commands as cmds
from learnfly import keys
from learnfly import messages as msg
from learnfly.arena_secret import ArenaSecretError, add_secret_option, resolve
from learnfly.clock import SimClock
from learnfly.command_auth import CommandVerifier
from learnfly.commands import CommandError
from learnfly.payloads import PayloadError
from learnfly.pose_guard import source_of
from learnfly.supervision import OrphanExit, ParentWatch, add_parent_option
from learnfly.transport import (
    DEFAULT_ENDPOINT,
    TransportError,
    add_remote_option,
    check_endpoint,
    check_host,
    check_remote,
    open_session,
)

log = logging.getLogger("fcc")
LOOP_PERIOD = 0.004  # s of wall time (a mocap pose wakes the loop before)
FCU_SILENT_WALL = 3.0  # s of wall without a new FCU stamp: the FCU is gone too


class FccProcess:
    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.core = FccCore(FccConfig(args.vehicle, args.body or args.vehicle,
                                      gcs_timeout=args.gcs_timeout,
                                      gcs_land_timeout=args.gcs_land_timeout,
                                      controller=args.controller,
                                      fence=Geofence.from_arena_file(args.arena)
                                      if args.arena else None,
                                      model=VehicleModel.load(args.model or args.vehicle,
                                                              args.profile),
                                      vision_by_capture=not args.lockstep))
        self.clock = SimClock(args.speed, confirm=3)  # no single first frame sets it
        self.secret = resolve(args.secret)
        # with the arena secret, only commands with the GCS's MAC are taken (issue 15)
        self.auth = CommandVerifier(self.secret) if self.secret is not None else None
        self.inbox: queue.Queue = queue.Queue()
        self.stop = threading.Event()
        self._events_logged = 0
        self.wake = threading.Event()  # a mocap pose arrived: the loop runs a pass now

    # ---- Zenoh callbacks (other threads: only enqueue, and wake the loop) --------------
    def _on_mocap(self, sample) -> None:
        m = msg.receive(sample, msg.decode_mocap, "mocap", log, now=self.clock.window_refs)
        if m is None:
            return
        self.clock.observe(m["capture_time"])
        self.inbox.put(("mocap", (m, *source_of(sample))))
        self.wake.set()  # the loop forwards it now, not at its next pass

    def _on_command(self, sample) -> None:
        if self.auth is not None and not self.auth.accepts(sample, log):
            return  # a foreign sender: counted in status "dropped" (reason "sender")
        got = cmds.receive(sample, log, now=self.clock.window_refs)  # counted in status "dropped"
        if got is None:
            return
        self.inbox.put(("command", got))

    # ---- main -------------------------------------------------------------------------
    def run(self) -> int:
        if self.args.lockstep:
            from fcc.lockstep_shell import LockstepFcc

            return LockstepFcc(self.core, self.args, self.stop).run()
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.telemetry import Telemetry

        a = self.args
        session = open_session(connect=a.zenoh_connect, secret=self.secret, role="fcc",
                               allow_remote=a.allow_remote)
        veh = a.vehicle
        body = a.body or veh
        subs = [session.declare_subscriber(keys.mocap_key(body), self._on_mocap),
                session.declare_subscriber(keys.command_key(veh), self._on_command)]
        pub_status = session.declare_publisher(keys.status_key(veh))
        pub_sp = session.declare_publisher(keys.setpoint_key(veh))
        log.info("zenoh: connected to %s; mocap %s, commands %s", a.zenoh_connect,
                 keys.mocap_key(body), keys.command_key(veh))
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        mavsdk.add_any_connection(a.fcu)
        log.info("waiting for the FCU on %s", a.fcu)
        system = mavsdk.first_autopilot(a.connect_timeout)
        if system is None:
            log.error("no autopilot on %s within %.0f s (is fcu-sim running?)", a.fcu,
                      a.connect_timeout)
            return 3
        tel = Telemetry(system)
        fcu = MavsdkExecutor(system, on_refused=self.core.events.append)
        log.info("FCU connected")
        next_status = 0.0
        parent = ParentWatch(a.parent_pid) if a.parent_pid is not None else None
        orphan, next_look, last_stamp, stamp_wall = OrphanExit(), 0.0, None, time.monotonic()
        try:
            while not self.stop.is_set():
                stamp = fcu_time(tel)  # the FCU's clock: it runs on when the mocap pauses
                if stamp is not None:
                    self.clock.observe(stamp)
                    if stamp != last_stamp:
                        last_stamp, stamp_wall = stamp, time.monotonic()
                if parent is not None and time.monotonic() >= next_look:
                    next_look = time.monotonic() + 0.25
                    if parent.gone() and self._orphan_done(
                            orphan, parent.pid, time.monotonic() - stamp_wall):
                        break
                t = self.clock.now()
                self._drain(t)
                if math.isfinite(t):
                    digest = read_fcu(tel)
                    if digest is not None:
                        self.core.on_fcu(t, digest)
                        fcu.on_fcu(digest)
                    for action in self.core.step(t):
                        fcu.execute(action)
                        if isinstance(action, SETPOINTS) and self.core.sent:
                            pub_sp.put(msg.encode_json(t, self.core.sent[-1].to_dict()))
                    fcu.tick()
                    while len(self.core.events) > self._events_logged:
                        log.info("event: %s", self.core.events[self._events_logged])
                        self._events_logged += 1
                    if time.monotonic() >= next_status:
                        next_status = time.monotonic() + 0.05 / max(a.speed, 1e-3)
                        pub_status.put(msg.encode_json(t, self.core.status()))
                self.wake.wait(LOOP_PERIOD)  # a pose ends the wait (issue 14 item 5)
                self.wake.clear()
        finally:
            fcu.close()
            for s in subs:
                s.undeclare()
            session.close()
            mavsdk.destroy()
        return 0

    def _mocap(self, t: float, m: dict, source, sn) -> None:
        self.core.on_mocap(t, m["capture_time"], np.array(m["position"]),
                           np.array(m["quaternion"]), bool(m["valid"]), source, sn)

    def _orphan_done(self, orphan: OrphanExit, pid: int, fcu_silent: float) -> bool:
        """The spawning gcs is gone: the GCS-lost hold and land run as for a lost link;
        exit once the FCU reports the vehicle disarmed on the ground, or has been silent
        for ``FCU_SILENT_WALL`` (it is gone too), at the latest after ``orphan.max_wall``."""
        if math.isnan(orphan.since):
            log.warning("the gcs that started this fcc (pid %d) is gone: holding and landing "
                        "as for a lost GCS link, then exiting", pid)
        fcu = self.core.fcu
        grounded = (not fcu.armed and not fcu.in_air) or fcu_silent > FCU_SILENT_WALL
        done = orphan.update(time.monotonic(), grounded)
        if done:
            log.warning("exiting: the gcs is gone and %s", "the FCU is silent" if
                        fcu_silent > FCU_SILENT_WALL else "the vehicle is disarmed on the "
                        "ground" if grounded else f"{orphan.max_wall:g} s of wall passed")
        return done

    def _drain(self, t: float) -> None:
        while True:
            try:
                kind, m = self.inbox.get_nowait()
            except queue.Empty:
                return
            if kind == "mocap":
                self._mocap(t, *m)
            else:
                t_sent, cmd = m
                try:
                    self.core.on_command(t if math.isfinite(t) else
                                         t_sent if math.isfinite(t_sent) else 0.0, cmd)
                except CommandError as exc:
                    log.warning("%s", exc)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="fcc",
        description="Companion computer: forwards mocap to the FCU, executes GCS commands, "
                    "streams set-points (MAVSDK to the FCU, Zenoh to the GCS). On several "
                    "hosts: docs/multi-host.md.")
    p.add_argument("--vehicle", default="antx", help="vehicle name (Zenoh keys; default antx)")
    p.add_argument("--body", default=None, help="mocap rigid body (default: the vehicle)")
    p.add_argument("--controller", default="px4", choices=CONTROLLERS,
                   help="position controller at start (the GCS can switch it in flight; "
                        "default px4)")
    p.add_argument("--model", default=None,
                   help="vehicle file the adaptive controllers believe (default: --vehicle)")
    p.add_argument("--profile", default=None, help="profile of that vehicle file (default: "
                   "its default)")
    p.add_argument("--fcu", default="udpin://127.0.0.1:14540",
                   help="MAVSDK connection URL of the FCU's API link, where this FCC "
                        "listens (default udpin://127.0.0.1:14540, PX4 SITL's 14540 + "
                        "instance; another host's address needs --allow-remote)")
    p.add_argument("--zenoh-connect", action="append", default=None, metavar="ENDPOINT",
                   help=f"Zenoh endpoint of the GCS (default {DEFAULT_ENDPOINT})")
    p.add_argument("--arena", default=None, metavar="ARENA",
                   help="arena file path (gcs/arenas/*.yaml): goto and table points outside "
                        "its flight volume, less a 0.2 m braking margin, are refused")
    p.add_argument("--speed", type=float, default=1.0, help="sim time / wall time of the run "
                   "(default 1)")
    p.add_argument("--lockstep", action="store_true",
                   help="lockstep with the arena (docs/contracts.md): plain MAVLink on the "
                        "--fcu port instead of MAVSDK, one core step per fcu-sim tick")
    p.add_argument("--gcs-timeout", type=float, default=1.0,
                   help="s of sim time without GCS messages before holding (default 1)")
    p.add_argument("--gcs-land-timeout", type=float, default=10.0,
                   help="s of sim time without GCS messages before landing (default 10)")
    p.add_argument("--connect-timeout", type=float, default=30.0,
                   help="wall s to wait for the FCU (default 30)")
    add_parent_option(p)
    add_secret_option(p)
    add_remote_option(p)
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"),
                   help="default INFO")
    a = p.parse_args(argv)
    if a.zenoh_connect is None:
        a.zenoh_connect = [DEFAULT_ENDPOINT]
    if not a.speed > 0:
        p.error(f"--speed {a.speed}: must be > 0")
    try:
        check_remote(a.allow_remote, resolve(a.secret))
        for endpoint in a.zenoh_connect:
            check_endpoint(endpoint, a.allow_remote)
        host = urlparse(a.fcu).hostname
        if host:  # udpin://HOST:PORT (serial:// and the like have none)
            check_host(host, a.allow_remote, "--fcu host")
    except (ArenaSecretError, TransportError) as exc:
        p.error(str(exc))
    return a


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s fcc %(levelname)s %(message)s")
    try:
        proc = FccProcess(args)
    except (TransportError, PayloadError, ValueError, ArenaSecretError) as exc:
        print(f"fcc: {exc}", file=sys.stderr)
        return 2

    def stop(signum, frame) -> None:
        log.info("signal %d: stopping", signum)
        proc.stop.set()

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        return proc.run()
    except TransportError as exc:
        print(f"fcc: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

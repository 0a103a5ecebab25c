"""``fcc`` -- the companion computer process: MAVSDK to the FCU, Zenoh to the GCS.

    fcc --vehicle antx [--fcu udpin://127.0.0.1:14540] [--zenoh-connect tcp/127.0.0.1:7447]
        [--body antx] [--speed 1]

A thin shell around :class:`fcc.core.FccCore`: it subscribes to its body's mocap poses and
to the GCS commands, reads the FCU telemetry through MAVSDK, calls ``core.step`` at
250 Hz of wall time and executes the actions: VISION_POSITION_ESTIMATE through MAVSDK's
Mocap plugin, position set-points through Offboard, arm / take-off / land / hold through
Action (these block on their COMMAND_ACK, so a worker thread runs them). It publishes its
status and every set-point it sent. Its clock is sim time: the newest mocap capture time
plus the wall time since, times ``--speed``.

MAVSDK covers everything the FCC needs; pymavlink is not used.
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

import numpy as np

from fcc.controllers import NAMES as CONTROLLERS
from fcc.controllers import VehicleModel
from fcc.core import Action, FccConfig, FccCore, FcuDigest
from learnfly import commands as cmds
from learnfly import keys
from learnfly import messages as msg
from learnfly.clock import SimClock
from learnfly.commands import CommandError
from learnfly.geometry import quat_to_euler
from learnfly.payloads import PayloadError
from learnfly.transport import DEFAULT_ENDPOINT, TransportError, open_session

log = logging.getLogger("fcc")
LOOP_PERIOD = 0.004  # s of wall time


class FccProcess:
    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.core = FccCore(FccConfig(args.vehicle, args.body or args.vehicle,
                                      gcs_timeout=args.gcs_timeout,
                                      gcs_land_timeout=args.gcs_land_timeout,
                                      controller=args.controller,
                                      model=VehicleModel.load(args.model or args.vehicle,
                                                              args.profile)))
        self.clock = SimClock(args.speed)
        self.inbox: queue.Queue = queue.Queue()
        self.jobs: queue.Queue = queue.Queue()
        self.stop = threading.Event()
        self.offboard_wanted = False
        self.offboard_active = False
        self._events_logged = 0
        self._failed = 0
        self._offboard_retry_at = 0.0

    # ---- Zenoh callbacks (other threads: only enqueue) --------------------------------
    def _on_mocap(self, sample) -> None:
        m = msg.receive(sample, msg.decode_mocap, "mocap", log)
        if m is None:
            return
        self.clock.observe(m["capture_time"])
        self.inbox.put(("mocap", m))

    def _on_command(self, sample) -> None:
        try:
            t, cmd = cmds.decode(bytes(sample.payload.to_bytes()))
        except cmds.CommandError as exc:
            self.core.rejected_commands += 1
            log.warning("bad command message: %s", exc)
            return
        self.inbox.put(("command", (t, cmd)))

    # ---- MAVSDK worker for blocking calls ---------------------------------------------
    def _worker(self) -> None:
        while not self.stop.is_set():
            try:
                kind, fn = self.jobs.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                fn()
                log.info("%s: done", kind)
            except Exception as exc:  # MAVSDK raises ActionError, OffboardError, ...
                log.warning("%s refused by the FCU: %s", kind, exc)
                self.core.events.append(f"{kind} refused by the FCU: {exc}")
                if kind == "offboard":
                    self.offboard_wanted = True  # retried on the next tick

    # ---- main -------------------------------------------------------------------------
    def run(self) -> int:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.action import Action as MavAction
        from mavsdk.plugins.mocap import (
            AngleBody,
            Covariance,
            Mocap,
            PositionBody,
            VisionPositionEstimate,
        )
        from mavsdk.plugins.offboard import Offboard
        from mavsdk.plugins.telemetry import Telemetry

        a = self.args
        session = open_session(connect=a.zenoh_connect)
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
        tel, action, offboard, mocap = (Telemetry(system), MavAction(system), Offboard(system),
                                        Mocap(system))
        log.info("FCU connected")
        worker = threading.Thread(target=self._worker, name="mavsdk-actions", daemon=True)
        worker.start()
        nan_cov = Covariance([math.nan])
        next_status = 0.0
        try:
            while not self.stop.is_set():
                t = self.clock.now()
                self._drain(t)
                if math.isfinite(t):
                    self._read_fcu(t, tel)
                    for act in self.core.step(t):
                        try:
                            self._execute(act, action, offboard, mocap, VisionPositionEstimate,
                                          PositionBody, AngleBody, nan_cov, pub_sp, t)
                        except Exception as exc:  # MAVSDK raises on a lost link: keep going
                            self._failed += 1
                            if self._failed in (1, 10, 100, 1000) or self._failed % 10000 == 0:
                                log.warning("%s not sent (%d so far): %s", act.kind,
                                            self._failed, exc)
                    if self.offboard_wanted and not self.offboard_active and \
                            time.monotonic() >= self._offboard_retry_at:
                        self.offboard_wanted = False
                        self._offboard_retry_at = time.monotonic() + 0.2  # no request flood
                        self.jobs.put(("offboard", lambda: self._start_offboard(offboard)))
                    while len(self.core.events) > self._events_logged:
                        log.info("event: %s", self.core.events[self._events_logged])
                        self._events_logged += 1
                    if time.monotonic() >= next_status:
                        next_status = time.monotonic() + 0.05 / max(a.speed, 1e-3)
                        pub_status.put(msg.encode_json(t, self.core.status()))
                time.sleep(LOOP_PERIOD)
        finally:
            for s in subs:
                s.undeclare()
            session.close()
            mavsdk.destroy()
        return 0

    def _start_offboard(self, offboard) -> None:
        offboard.start()
        self.offboard_active = True

    def _drain(self, t: float) -> None:
        while True:
            try:
                kind, m = self.inbox.get_nowait()
            except queue.Empty:
                return
            if kind == "mocap":
                self.core.on_mocap(t, m["capture_time"], np.array(m["position"]),
                                   np.array(m["quaternion"]), bool(m["valid"]))
            else:
                t_sent, cmd = m
                try:
                    self.core.on_command(t if math.isfinite(t) else
                                         t_sent if math.isfinite(t_sent) else 0.0, cmd)
                except CommandError as exc:
                    log.warning("%s", exc)

    def _read_fcu(self, t: float, tel) -> None:
        try:
            pv = tel.position_velocity_ned()
            mode = tel.flight_mode()
            armed, in_air = tel.armed(), tel.in_air()
        except Exception:  # no telemetry yet
            return
        p, v = pv.position, pv.velocity
        mode_name = getattr(mode, "name", str(mode))
        self.core.on_fcu(t, FcuDigest(armed=bool(armed), in_air=bool(in_air), mode=mode_name,
                                      position=np.array([p.north_m, p.east_m, p.down_m]),
                                      velocity=np.array([v.north_m_s, v.east_m_s,
                                                         v.down_m_s]), t=t))
        if mode_name != "OFFBOARD":
            self.offboard_active = False

    def _execute(self, act: Action, action, offboard, mocap, VisionPositionEstimate,
                 PositionBody, AngleBody, nan_cov, pub_sp, t) -> None:
        from mavsdk.plugins.offboard import (
            AccelerationNed,
            Attitude,
            PositionNedYaw,
            VelocityNedYaw,
        )

        k = act.kind
        if k == "vision":
            p = act.args["position"]
            roll, pitch, yaw = quat_to_euler(np.asarray(act.args["quaternion"], dtype=float))
            est = VisionPositionEstimate(int(act.args["capture_time"] * 1e6),
                                         PositionBody(float(p[0]), float(p[1]), float(p[2])),
                                         AngleBody(roll, pitch, yaw), nan_cov, 0)
            mocap.set_vision_position_estimate(est)
        elif k == "setpoint":
            p = act.args["position"]
            yaw_deg = math.degrees(act.args.get("yaw", 0.0))
            pos = PositionNedYaw(float(p[0]), float(p[1]), float(p[2]), yaw_deg)
            if "velocity" in act.args:  # the L1 augmentation: position + feed-forwards
                v = np.nan_to_num(np.asarray(act.args["velocity"], dtype=float))
                a = np.nan_to_num(np.asarray(act.args["acceleration"], dtype=float))
                offboard.set_position_velocity_acceleration_ned(
                    pos, VelocityNedYaw(float(v[0]), float(v[1]), float(v[2]), yaw_deg),
                    AccelerationNed(float(a[0]), float(a[1]), float(a[2])))
            else:
                offboard.set_position_ned(pos)
            sent = self.core.sent[-1] if self.core.sent else None
            pub_sp.put(msg.encode_json(t, {"j": sent.j if sent else -1,
                                           "k": sent.k if sent else -1,
                                           "position": list(map(float, p))}))
        elif k == "attitude":  # MRAC: attitude + normalised thrust (SET_ATTITUDE_TARGET)
            roll, pitch, yaw = quat_to_euler(np.asarray(act.args["q"], dtype=float))
            offboard.set_attitude(Attitude(math.degrees(roll), math.degrees(pitch),
                                           math.degrees(yaw), float(act.args["thrust"])))
        elif k == "offboard":
            self.offboard_wanted = True
        elif k == "arm":
            self.jobs.put(("arm", action.arm))
        elif k == "disarm":
            self.jobs.put(("disarm", action.disarm))
        elif k == "takeoff":
            alt = act.args["altitude"]

            def takeoff() -> None:
                action.set_takeoff_altitude(alt)
                action.takeoff()
            self.jobs.put(("takeoff", takeoff))
        elif k == "land":
            self.offboard_active = False
            self.jobs.put(("land", action.land))
        elif k == "hold":
            self.jobs.put(("hold", action.hold))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="fcc", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Companion computer: forwards mocap to the FCU, executes GCS commands, "
                    "streams set-points (MAVSDK to the FCU, Zenoh to the GCS).")
    p.add_argument("--vehicle", default="antx", help="vehicle name (Zenoh keys)")
    p.add_argument("--body", default=None, help="mocap rigid body (default: the vehicle)")
    p.add_argument("--controller", default="px4", choices=CONTROLLERS,
                   help="position controller at start (the GCS can switch it in flight)")
    p.add_argument("--model", default=None,
                   help="vehicle file the adaptive controllers believe (default: --vehicle)")
    p.add_argument("--profile", default=None, help="profile of that vehicle file")
    p.add_argument("--fcu", default="udpin://127.0.0.1:14540",
                   help="MAVSDK connection URL of the FCU's API link (14540 + instance)")
    p.add_argument("--zenoh-connect", action="append", default=None, metavar="ENDPOINT",
                   help=f"Zenoh endpoint of the GCS (default {DEFAULT_ENDPOINT})")
    p.add_argument("--speed", type=float, default=1.0, help="sim time / wall time of the run")
    p.add_argument("--gcs-timeout", type=float, default=1.0,
                   help="s of sim time without GCS messages before holding")
    p.add_argument("--gcs-land-timeout", type=float, default=10.0,
                   help="s of sim time without GCS messages before landing")
    p.add_argument("--connect-timeout", type=float, default=30.0,
                   help="wall s to wait for the FCU")
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    a = p.parse_args(argv)
    if a.zenoh_connect is None:
        a.zenoh_connect = [DEFAULT_ENDPOINT]
    if not a.speed > 0:
        p.error(f"--speed {a.speed}: must be > 0")
    return a


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s fcc %(levelname)s %(message)s")
    try:
        proc = FccProcess(args)
    except (TransportError, PayloadError, ValueError) as exc:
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

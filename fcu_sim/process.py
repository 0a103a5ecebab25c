"""``fcu-sim``: the FCU simulator as a process -- a PX4 SITL stand-in that MAVSDK,
QGroundControl and MAVProxy fly.

The shell around the in-process :class:`fcu_sim.harness.Simulation`: it paces sim time at
``--speed`` × wall time, polls the MAVLink links and runs the endpoint core every 4 ms of
sim time (a sim task, so messages act at sim instants), publishes the world truth on
Zenoh at 250 Hz of sim time, logs on stderr and shuts down cleanly on SIGINT / SIGTERM.
See ``docs/fcu_sim.md``.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from fcu_sim.geofence import Geofence
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.mavlink.link import LinkError, UdpLink
from fcu_sim.mavlink.signing import SigningKeyError, load_key
from learnfly import keys

log = logging.getLogger("fcu-sim")
IO_PERIOD = 0.004  # s of sim time: link polling, telemetry, truth (250 Hz)
MAX_CHUNK = 0.02  # s of sim time stepped between two looks at the wall clock
SLIP_WALL = 0.25  # s: when the sim is this far behind real time, stop trying to catch up
GRACE_WALL = 1.0  # s of wall after start in which falling behind is not reported
HOST = "127.0.0.1"


def _positive(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def _origin(text: str) -> GeodeticOrigin:
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
        return GeodeticOrigin(lat, lon, alt)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"origin {text!r}: expected LAT,LON,ALT in degrees "
                                         f"and metres AMSL ({exc})") from exc


def _arena(text: str) -> Geofence:
    try:
        return Geofence.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return name.strip(), float(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--param {text!r}: expected NAME=VALUE, e.g. "
                                         "COM_OBL_RC_ACT=4") from exc


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fcu-sim",
        description="PX4-compatible MAVLink autopilot and world simulator (SITL). Instance N "
                    "uses the ports of PX4 SITL instance N and MAVLink system id 1+N.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        epilog="Example: fcu-sim --vehicle antx --instance 0 --speed 2; then fly it with "
               "MAVSDK on udpin://0.0.0.0:14540 or MAVProxy --master=udpin:127.0.0.1:14550.")
    g = p.add_argument_group("simulation")
    g.add_argument("--vehicle", default="antx", help="vehicle config in fcu_sim/vehicles")
    g.add_argument("--profile", default=None, help="profile of the vehicle config")
    g.add_argument("--instance", type=int, default=0, help="instance number i (0-99): ports "
                   "and system id")
    g.add_argument("--speed", type=_positive, default=1.0, help="sim time / wall time")
    g.add_argument("--seed", type=int, default=0, help="seed of every noise source")
    g.add_argument("--no-noise", action="store_true", help="noise-free sensors")
    g.add_argument("--duration", type=_positive, default=None,
                   help="exit after this many seconds of sim time (default: run until "
                        "SIGINT/SIGTERM)")
    g.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a PX4 parameter at start (repeatable)")
    g.add_argument("--setpoint-delay", default="0", metavar="S|vehicle",
                   help="extra latency of offboard set-points before the commander sees them: "
                        "seconds, or 'vehicle' for the vehicle file's setpoint_link.delay (the "
                        "arena's transport chain the thesis' models include; gcs fly uses it)")
    g.add_argument("--vision", choices=("auto", "internal", "mavlink"), default="auto",
                   help="position source: the in-process camera model, external "
                        "VISION_POSITION_ESTIMATE/ODOMETRY, or auto (in-process until the "
                        "first external vision message)")
    g.add_argument("--origin", type=_origin, default=GeodeticOrigin(),
                   metavar="LAT,LON,ALT", help="geodetic origin of the arena (deg, deg, m AMSL)")
    g.add_argument("--arena", type=_arena, default=Geofence.arena(), metavar="LxWxH",
                   help="geofence box in metres (north x east x height), centred on the origin")
    g.add_argument("--no-geofence", action="store_true", help="disable the geofence")
    g.add_argument("--name", default=None, help="vehicle name in Zenoh keys (default: "
                   "the vehicle, with _N appended for instance N > 0)")
    m = p.add_argument_group("MAVLink (UDP on 127.0.0.1)")
    m.add_argument("--sysid", type=int, default=None, help="MAVLink system id (default 1+i)")
    m.add_argument("--api-port", type=int, default=None,
                   help="API/offboard link destination port (default 14540+i; MAVSDK listens)")
    m.add_argument("--api-bind-port", type=int, default=None, help="API link local port "
                   "(default 14580+i)")
    m.add_argument("--gcs-port", type=int, default=14550, help="GCS link destination port "
                   "(QGroundControl / MAVProxy listen there)")
    m.add_argument("--gcs-bind-port", type=int, default=None, help="GCS link local port "
                   "(default 18570+i)")
    m.add_argument("--no-gcs-link", action="store_true", help="open the API link only")
    m.add_argument("--signing-key", default=None, metavar="FILE",
                   help="require MAVLink 2 signing on the GCS link with the key in FILE (64 "
                        "hex digits, or a passphrase whose SHA-256 is the key, as MAVProxy's "
                        "'signing key'); the API link stays unsigned (MAVSDK has no signing)")
    z = p.add_argument_group("Zenoh (world truth on learnfly/world/<name>/truth)")
    z.add_argument("--zenoh-connect", action="append", default=None, metavar="ENDPOINT",
                   help="endpoint to connect to (repeatable; default tcp/127.0.0.1:7447, "
                        "where the GCS listens)")
    z.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (repeatable)")
    z.add_argument("--no-zenoh", action="store_true", help="do not publish the truth")
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    return p


@dataclass
class Pacer:
    """Real-time pacing: sim time = speed × wall time; records what it could not keep."""

    speed: float
    wall0: float = 0.0
    sim0: float = 0.0
    slips: int = 0
    slipped_wall: float = 0.0
    max_lag_wall: float = 0.0
    last_warning: float = -math.inf
    history: list = field(default_factory=list)

    def start(self, wall: float, sim_t: float) -> None:
        self.wall0, self.sim0 = wall, sim_t

    def lag(self, wall: float, sim_t: float) -> float:
        """How far sim time is behind its target, in sim seconds (negative: ahead)."""
        return self.sim0 + self.speed * (wall - self.wall0) - sim_t

    def slip(self, wall: float, sim_t: float) -> float:
        """Give up catching up: re-anchor to now. Returns the wall time given up."""
        lost = self.lag(wall, sim_t) / self.speed
        self.slips += 1
        self.slipped_wall += lost
        self.start(wall, sim_t)
        return lost


class FcuSimProcess:
    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.stop = False
        self.sim = None
        self.links: dict[str, UdpLink] = {}
        self.endpoint: Endpoint | None = None
        self.zenoh = None
        self.publisher = None
        self._zenoh_thread: threading.Thread | None = None
        self.truth_count = 0
        i = args.instance
        self.sysid = args.sysid if args.sysid is not None else 1 + i
        self.name = args.name or (args.vehicle if i == 0 else f"{args.vehicle}_{i}")

    # ---- set-up -----------------------------------------------------------------------
    def setup(self) -> None:
        from fcu_sim.harness import Simulation, compile_kernels
        from learnfly.px4 import ParamError

        a = self.args
        took = compile_kernels(a.vehicle)  # before the real-time loop: no mid-flight stall
        log.info("kernels ready in %.1f s (compiled once, then cached)", took)
        self.sim = Simulation.create(a.vehicle, a.profile, seed=a.seed, noise=not a.no_noise,
                                     setpoint_delay=_setpoint_delay(a))
        params = self.sim.params
        if not a.no_geofence:
            self.sim.commander.geofence = a.arena
            params.set("GF_ACTION", 2, source="fcu-sim arena default")  # hold, then land
        for name, value in a.param:
            try:
                params.set(name, value, source="--param")
            except ParamError as exc:
                raise SystemExit(f"fcu-sim: error: {exc}") from exc
        key = load_key(a.signing_key) if a.signing_key else None
        i = a.instance
        api = UdpLink("api", "onboard", (HOST, a.api_bind_port or 14580 + i),
                      (HOST, a.api_port or 14540 + i), self.sysid)
        self.links["api"] = api
        if not a.no_gcs_link:
            self.links["gcs"] = UdpLink("gcs", "gcs", (HOST, a.gcs_bind_port or 18570 + i),
                                        (HOST, a.gcs_port), self.sysid, signing_key=key)
        for link in self.links.values():
            link.open()
            log.info("%s link: bound udp %s:%d, sending to %s:%d%s", link.name,
                     *link.bind_addr, *link.remote, " (signed)" if link.checker else "")
        cfg = EndpointConfig(sysid=self.sysid, instance=i, origin=a.origin, vision=a.vision)
        self.endpoint = Endpoint(self.sim, cfg, {n: lk.kind for n, lk in self.links.items()})
        if not a.no_zenoh:
            from learnfly.transport import session_config

            connect = a.zenoh_connect if a.zenoh_connect is not None else \
                ["tcp/127.0.0.1:7447"] if not a.zenoh_listen else []
            session_config(listen=a.zenoh_listen, connect=connect)  # bad endpoints: exit 1
            self._zenoh_thread = threading.Thread(target=self._open_zenoh,
                                                  args=(a.zenoh_listen, connect), daemon=True)
            self._zenoh_thread.start()
        # warm up before real time starts: the jitted physics and the loops' first calls
        # compile, and pymavlink builds its packers, in the first ~0.1 s of sim time
        self.sim.run(0.3)
        warm = mav.MAVLink(None, self.sysid, 1)
        for _, msg in self.endpoint.periodic(self.sim.t, time.time()):
            msg.pack(warm)
        for sched in self.endpoint.schedules.values():
            sched.next_due = dict.fromkeys(sched.next_due, self.sim.t)
        self.sim.add_task(IO_PERIOD, self._io_tick, "mavlink")

    def _open_zenoh(self, listen: list[str], connect: list[str]) -> None:
        """Open the Zenoh session in the background: the autopilot flies at once, and the
        truth is published from the moment the session is up (the hub may start later)."""
        from learnfly.transport import TransportError, open_session

        key_expr = keys.truth_key(self.name)
        warned = False
        while not self.stop:
            try:
                session = open_session(listen=listen, connect=connect, wait=2.0)
            except TransportError as exc:
                if not warned:
                    log.warning("zenoh: %s; retrying, the truth is published once it opens",
                                exc)
                    warned = True
                time.sleep(0.5)
                continue
            if self.stop:
                session.close()
                return
            self.zenoh = session
            self.publisher = session.declare_publisher(key_expr)
            log.info("zenoh: publishing %s (listen %s, connect %s)", key_expr, listen, connect)
            return

    # ---- the 250 Hz I/O task (runs inside the sim, at sim instants) ---------------------
    def _send(self, out) -> None:
        for link_name, msg in out:
            if msg.get_type() == "STATUSTEXT" and msg.chunk_seq == 0:
                log.info("STATUSTEXT[%d] %s", msg.severity, _text(msg.text))
            targets = self.links.values() if link_name is None else (self.links[link_name],)
            for link in targets:
                link.send(msg)

    def _io_tick(self, sim, t: float) -> None:
        wall = time.time()
        ep = self.endpoint
        for name, link in self.links.items():
            for msg in link.poll():
                try:
                    out = ep.handle(msg, name, t, wall)
                except Exception:  # a bug in a handler must not stop the autopilot
                    ep.counters["handler_exceptions"] += 1
                    if ep.counters["handler_exceptions"] <= 3:
                        log.exception("handling %s from the %s link", msg.get_type(), name)
                    continue
                self._send(out)
        self._send(ep.periodic(t, wall))
        while ep.events:
            log.info("%s", ep.events.pop(0))
        if self.publisher is not None:
            self._publish_truth(t)

    def _publish_truth(self, t: float) -> None:
        from learnfly.payloads import encode_truth

        b = self.sim.body
        payload = encode_truth(t, b.position, b.quaternion, b.velocity, b.rates,
                               bool(b.on_ground), self.sim.commander.armed)
        self.publisher.put(payload)
        self.truth_count += 1

    # ---- real-time loop -----------------------------------------------------------------
    def run(self) -> int:
        a = self.args
        sim = self.sim
        pacer = Pacer(a.speed)
        wall_start, cpu_start = time.monotonic(), time.process_time()
        pacer.start(wall_start, sim.t)
        sim_start = sim.t
        log.info("running %s (sysid %d) at speed %g", a.vehicle, self.sysid, a.speed)
        end = math.inf if a.duration is None else sim.t + a.duration
        while not self.stop and sim.t < end - 1e-9:
            now = time.monotonic()
            lag = pacer.lag(now, sim.t)
            if lag >= sim.dt:
                sim.run(min(lag, MAX_CHUNK, end - sim.t))
                if lag / a.speed > SLIP_WALL and now - wall_start < GRACE_WALL:
                    pacer.start(time.monotonic(), sim.t)  # start-up: re-anchor silently
                elif lag / a.speed > SLIP_WALL:
                    lost = pacer.slip(time.monotonic(), sim.t)
                    if now - pacer.last_warning > 5.0:
                        pacer.last_warning = now
                        achieved = (sim.t - sim_start) / max(1e-9, now - wall_start)
                        log.warning("cannot keep up with --speed %g: %.2f s of wall time "
                                    "behind (achieved %.2fx so far, %d slips); sim time now "
                                    "runs slower than requested", a.speed, lost, achieved,
                                    pacer.slips)
            else:
                time.sleep(min(-lag / a.speed, 0.002) if lag < 0 else 0.0005)
        wall = time.monotonic() - wall_start
        cpu = time.process_time() - cpu_start
        sim_time = sim.t - sim_start
        achieved = sim_time / max(wall, 1e-9)
        keeps_up = pacer.slips == 0
        log.info("summary: sim %.2f s in wall %.2f s: achieved speed %.3f (requested %g), "
                 "slips %d (%.2f s wall), keeps_up %s, cpu %.2f s (%.0f%% of one core), "
                 "truth messages %d", sim_time, wall, achieved, a.speed, pacer.slips,
                 pacer.slipped_wall, keeps_up, cpu, 100 * cpu / max(wall, 1e-9),
                 self.truth_count)
        ep_counts = dict(self.endpoint.counters)
        log.info("summary: endpoint %s", ep_counts)
        lat = sorted(self.endpoint.vision_latency)
        if lat:
            log.info("summary: vision capture->fusion latency p50 %.1f ms, p99 %.1f ms, max "
                     "%.1f ms (%d samples, sim time)", 1e3 * lat[len(lat) // 2],
                     1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))], 1e3 * lat[-1],
                     len(lat))
        for link in self.links.values():
            log.info("summary: %s link %s%s", link.name, dict(link.counters),
                     f" signing {link.signing_counters}" if link.checker else "")
        return 0

    def close(self) -> None:
        self.stop = True
        for link in self.links.values():
            link.close()
        if self._zenoh_thread is not None:
            self._zenoh_thread.join(5.0)
        if self.zenoh is not None:
            try:
                self.zenoh.close()
            except Exception:  # noqa: BLE001 -- closing on shutdown: nothing left to do
                pass


def _text(raw) -> str:
    if isinstance(raw, bytes | bytearray):
        return raw.decode("utf-8", errors="replace").rstrip("\x00")
    return str(raw)


def _setpoint_delay(a: argparse.Namespace) -> float:
    """--setpoint-delay: 'vehicle' = the vehicle file's setpoint_link.delay (the arena's
    Wi-Fi/ROS/serial chain behind the identified models, eqs. 9.12-10.13), or seconds."""
    if a.setpoint_delay == "vehicle":
        from fcu_sim.vehicle import load_vehicle

        return load_vehicle(a.vehicle, a.profile).setpoint_link.delay
    try:
        value = float(a.setpoint_delay)
    except ValueError:
        value = -1.0
    if not 0.0 <= value <= 2.0:
        raise ValueError(f"--setpoint-delay {a.setpoint_delay!r}: must be 'vehicle' or seconds "
                         "in [0, 2]")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0 <= args.instance <= 99:
        parser.error(f"--instance {args.instance}: must be in 0-99")
    if args.sysid is not None and not 1 <= args.sysid <= 255:
        parser.error(f"--sysid {args.sysid}: must be in 1-255")
    for opt in ("api_port", "api_bind_port", "gcs_port", "gcs_bind_port"):
        v = getattr(args, opt)
        if v is not None and not 1 <= v <= 65535:
            parser.error(f"--{opt.replace('_', '-')} {v}: must be a UDP port in 1-65535")
    logging.basicConfig(stream=sys.stderr, level=args.log_level,
                        format=f"%(asctime)s fcu-sim[{args.instance}] %(levelname)s "
                               "%(message)s")
    proc = FcuSimProcess(args)

    def on_signal(signum, frame):  # noqa: ARG001
        log.info("signal %s: shutting down", signal.Signals(signum).name)
        proc.stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        proc.setup()
        return proc.run()
    except (LinkError, SigningKeyError) as exc:
        print(f"fcu-sim: error: {exc.args[-1] if isinstance(exc, LinkError) else exc}",
              file=sys.stderr)
        return 1
    except FileNotFoundError as exc:
        print(f"fcu-sim: error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:  # config errors (vehicle, params, zenoh endpoints)
        print(f"fcu-sim: error: {exc}", file=sys.stderr)
        return 1
    finally:
        proc.close()


if __name__ == "__main__":
    sys.exit(main())

"""The options of ``fcu-sim``: the argument parser, the checks of each value (a broken rule
is an argparse error, exit 2, that names the option, the value and the rule) and the values
derived from them (system id, vehicle name, set-point delay). See ``docs/fcu_sim.md``.
"""

from __future__ import annotations

import argparse
import math

from fcu_sim.geofence import Geofence
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from learnfly.supervision import add_parent_option
from learnfly.transport import TransportError, add_remote_option, check_host, check_remote

MAX_TELEMETRY_HZ = 250.0  # the I/O rate: the telemetry is never faster than the links


def _positive(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def _telemetry_rate(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not 0.0 <= v <= MAX_TELEMETRY_HZ:
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 (off) or a rate in "
                                         f"(0, {MAX_TELEMETRY_HZ:g}] Hz")
    return v


def _origin(text: str) -> GeodeticOrigin:
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
        return GeodeticOrigin(lat, lon, alt)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"origin {text!r}: expected LAT,LON,ALT in degrees "
                                         f"and metres AMSL ({exc})") from exc


def _start(text: str) -> tuple[float, float]:
    try:
        n, e = (float(x) for x in text.split(","))
        if not (math.isfinite(n) and math.isfinite(e)):
            raise ValueError("not finite")
        return n, e
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"start {text!r}: expected NORTH,EAST in metres "
                                         f"({exc})") from exc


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
    _o = GeodeticOrigin()
    p = argparse.ArgumentParser(
        prog="fcu-sim",
        description="PX4-compatible MAVLink autopilot and world simulator (SITL). Instance N "
                    "uses the ports of PX4 SITL instance N and MAVLink system id 1+N.",
        epilog="Example: fcu-sim --vehicle antx --instance 0 --speed 2; then fly it with "
               "MAVSDK on udpin://127.0.0.1:14540 or MAVProxy --master=udpin:127.0.0.1:14550. "
               "On several hosts: docs/multi-host.md.")
    g = p.add_argument_group("simulation")
    g.add_argument("--vehicle", default="antx",
                   help="vehicle description in learnfly/vehicles (default antx)")
    g.add_argument("--profile", default=None, help="profile of the vehicle config (default: the "
                   "vehicle file's default)")
    g.add_argument("--instance", type=int, default=0, help="instance number i (0-99): ports "
                   "and system id (default 0)")
    g.add_argument("--speed", type=_positive, default=1.0, help="sim time / wall time (default 1)")
    g.add_argument("--seed", type=int, default=0, help="seed of every noise source (default 0)")
    g.add_argument("--no-noise", action="store_true", help="noise-free sensors")
    g.add_argument("--start", type=_start, default=(0.0, 0.0), metavar="N,E",
                   help="where the vehicle stands at t = 0 (NED metres on the floor; "
                        "default 0,0)")
    g.add_argument("--lockstep", action="store_true",
                   help="lockstep with the arena (docs/contracts.md): sim time runs only as "
                        "far as the GCS grants on Zenoh, as fast as the CPUs allow, and each "
                        "4 ms tick waits for the FCC's done marker on the API link")
    g.add_argument("--duration", type=_positive, default=None,
                   help="exit after this many seconds of sim time (default: run until "
                        "SIGINT/SIGTERM)")
    add_parent_option(g)
    g.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a PX4 parameter at start (repeatable)")
    g.add_argument("--setpoint-delay", default="0", metavar="S|vehicle",
                   help="extra latency of offboard set-points before the commander sees them: "
                        "seconds, or 'vehicle' for the vehicle file's setpoint_link.delay (the "
                        "arena's transport chain the thesis' models include; gcs fly uses it; "
                        "default 0)")
    g.add_argument("--vision", choices=("auto", "internal", "mavlink"), default="auto",
                   help="position source: the in-process camera model, external "
                        "VISION_POSITION_ESTIMATE/ODOMETRY, or auto (in-process until the "
                        "first external vision message; default auto)")
    g.add_argument("--origin", type=_origin, default=GeodeticOrigin(),
                   metavar="LAT,LON,ALT",
                   help="geodetic origin of the arena (deg, deg, m AMSL; default "
                        f"{_o.lat_deg:g},{_o.lon_deg:g},{_o.alt_m:g}; gcs fly --spawn passes "
                        "the arena file's)")
    g.add_argument("--arena", type=_arena, default=Geofence.arena(), metavar="LxWxH",
                   help="geofence box in metres (north x east x height), centred on the origin "
                        "(default 12x6x4)")
    g.add_argument("--no-geofence", action="store_true", help="disable the geofence")
    g.add_argument("--name", default=None, help="vehicle name in Zenoh keys (default: "
                   "the vehicle, with _N appended for instance N > 0)")
    g.add_argument("--log-dir", default=None, metavar="DIR|none",
                   help="onboard ULog files, one per arming, served by the MAVLink log "
                        "protocol (default: <tmp>/fcu-sim-<sysid>/log; none: no log)")
    m = p.add_argument_group("MAVLink (UDP; on 127.0.0.1 unless --allow-remote)")
    m.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                   help="local address of both links (default 127.0.0.1; PX4's mavlink -n)")
    m.add_argument("--api-host", default="127.0.0.1", metavar="ADDR",
                   help="API link destination host, where the FCC / MAVSDK listens (default "
                        "127.0.0.1; PX4's mavlink -t)")
    m.add_argument("--gcs-host", default="127.0.0.1", metavar="ADDR",
                   help="GCS link destination host (default 127.0.0.1; off loopback it "
                        "needs --signing-key)")
    m.add_argument("--sysid", type=int, default=None, metavar="ID",
                   help="MAVLink system id (default 1+i)")
    m.add_argument("--api-port", type=int, default=None, metavar="PORT",
                   help="API/offboard link destination port (default 14540+i; MAVSDK listens)")
    m.add_argument("--api-bind-port", type=int, default=None, metavar="PORT",
                   help="API link local port (default 14580+i)")
    m.add_argument("--gcs-port", type=int, default=14550, metavar="PORT",
                   help="GCS link destination port (default 14550: QGroundControl / MAVProxy "
                        "listen there)")
    m.add_argument("--gcs-bind-port", type=int, default=None, metavar="PORT",
                   help="GCS link local port (default 18570+i)")
    m.add_argument("--onboard-port", type=int, default=None, metavar="PORT",
                   help="open a second onboard link to --api-host:PORT (as PX4 SITL's onboard "
                        "link, remote 14030+i; off by default): gcs up puts the FCC there and "
                        "leaves the API link to your MAVSDK script; with --lockstep the FCC's "
                        "tick exchange runs on it")
    m.add_argument("--onboard-bind-port", type=int, default=None, metavar="PORT",
                   help="that link's local port (default 14280+i, PX4 SITL's)")
    m.add_argument("--no-gcs-link", action="store_true", help="open the API link only")
    m.add_argument("--signing-key", default=None, metavar="FILE",
                   help="require MAVLink 2 signing on the GCS link with the key in FILE (64 "
                        "hex digits, or a passphrase whose SHA-256 is the key, as MAVProxy's "
                        "'signing key'); the API link stays unsigned (MAVSDK has no signing)")
    z = p.add_argument_group("Zenoh (world truth on learnfly/world/<name>/truth, FCU "
                             "telemetry on learnfly/fcu/<name>/telemetry)")
    z.add_argument("--zenoh-connect", action="append", default=None, metavar="ENDPOINT",
                   help="endpoint to connect to (repeatable; default tcp/127.0.0.1:7447, "
                        "where the GCS listens)")
    z.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (repeatable)")
    z.add_argument("--telemetry-hz", type=_telemetry_rate, default=50.0, metavar="HZ",
                   help="rate of the FCU telemetry (estimate, attitude and thrust set-points) "
                        "in Hz of sim time; 0 = off (default 50)")
    z.add_argument("--secret", default=None, metavar="FILE",
                   help="the arena secret file (authenticated Zenoh hub; default "
                        "$LEARNFLY_ARENA_SECRET, else an open arena)")
    add_remote_option(z)
    z.add_argument("--no-zenoh", action="store_true", help="do not publish the truth nor the "
                   "telemetry")
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"),
                   help="default INFO")
    return p


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse and check the command line (exits 2 with a message on a broken rule)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0 <= args.instance <= 99:
        parser.error(f"--instance {args.instance}: must be in 0-99")
    if args.sysid is not None and not 1 <= args.sysid <= 255:
        parser.error(f"--sysid {args.sysid}: must be in 1-255")
    for opt in ("api_port", "api_bind_port", "gcs_port", "gcs_bind_port", "onboard_port",
                "onboard_bind_port"):
        v = getattr(args, opt)
        if v is not None and not 1 <= v <= 65535:
            parser.error(f"--{opt.replace('_', '-')} {v}: must be a UDP port in 1-65535")
    from learnfly.arena_secret import ArenaSecretError, resolve

    try:
        secret = resolve(args.secret)
        check_remote(args.allow_remote, secret)
        for opt in ("bind", "api_host", "gcs_host"):
            setattr(args, opt, check_host(getattr(args, opt), args.allow_remote,
                                          f"--{opt.replace('_', '-')}"))
    except (ArenaSecretError, TransportError) as exc:
        parser.error(str(exc))
    if not args.no_gcs_link and args.gcs_host != "127.0.0.1" and args.signing_key is None:
        parser.error(f"--gcs-host {args.gcs_host}: a GCS link off loopback needs "
                     "--signing-key FILE (MAVLink 2 signing)")
    return args


def sysid(a: argparse.Namespace) -> int:
    """MAVLink system id: ``--sysid``, else 1 + instance."""
    return a.sysid if a.sysid is not None else 1 + a.instance


def vehicle_name(a: argparse.Namespace) -> str:
    """Name in the Zenoh keys: ``--name``, else the vehicle (``_N`` for instance N > 0)."""
    return a.name or (a.vehicle if a.instance == 0 else f"{a.vehicle}_{a.instance}")


def setpoint_delay(a: argparse.Namespace) -> float:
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

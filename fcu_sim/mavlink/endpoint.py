"""The MAVLink endpoint core: decoded messages in, actions on the simulation and replies
out. No sockets and no clocks: the shell passes sim time ``t`` and wall time ``wall``
(Unix seconds, only for SYSTEM_TIME) into every call and sends what comes back.

Replies go to the link a request came from; STATUSTEXT (the commander's refusals and
failsafes, and our own) go to every link. Semantics are PX4's, see ``docs/fcu_sim.md``
§2-§4; each handler says which PX4 rule it follows.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.mavlink import params as pcodec
from fcu_sim.mavlink import setpoints
from fcu_sim.mavlink.commands import run_command, set_mode
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.mavlink.streams import StreamSchedule
from fcu_sim.mavlink.telemetry import TelemetryBuilder
from learnfly.px4 import NavState, ParamError

STATUSTEXT_LEN = 50
REFUSAL_TEXT_PERIOD = 1.0  # s: at most one STATUSTEXT per refusal reason per second
PARAM_LIST_PERIOD = 0.5  # s: a flood of PARAM_REQUEST_LIST gets one answer per period


@dataclass(frozen=True)
class EndpointConfig:
    sysid: int = 1
    compid: int = 1
    instance: int = 0
    origin: GeodeticOrigin = GeodeticOrigin()
    vision: str = "auto"  # "internal" | "mavlink" | "auto" (internal until MAVLink vision)

    def __post_init__(self):
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"sysid = {self.sysid}, must be in [1, 255]")
        if self.vision not in ("internal", "mavlink", "auto"):
            raise ValueError(f"vision = {self.vision!r}, must be internal, mavlink or auto")


Out = list[tuple[str | None, object]]  # (link name or None for every link, message)


class Endpoint:
    """PX4's MAVLink module for one vehicle. ``links`` maps link name -> kind
    ("onboard" or "gcs")."""

    def __init__(self, sim, config: EndpointConfig, links: dict[str, str]):
        self.sim = sim
        self.cfg = config
        self.schedules = {name: StreamSchedule(kind) for name, kind in links.items()}
        self.telemetry = TelemetryBuilder(sim, config.origin, config.instance)
        self.counters: Counter[str] = Counter()
        self._last_refusal_text: dict[str, float] = {}
        self._last_param_list: dict[str, float] = {}
        self._text_id = 0
        self._vision_external = config.vision == "mavlink"
        if self._vision_external:
            sim.vision_enabled = False
        self.events: list[str] = []  # human-readable notes for the shell's log
        # capture -> fusion latency of external vision, sim seconds (the last 100,000)
        self.vision_latency: deque[float] = deque(maxlen=100_000)

    # ---- periodic ---------------------------------------------------------------------
    def periodic(self, t: float, wall: float) -> Out:
        """Telemetry due at ``t`` on each link, then queued status texts."""
        out: Out = []
        for name, sched in self.schedules.items():
            for msg_id in sched.due(t):
                msg = self._build(msg_id, t, wall)
                if msg is not None:
                    out.append((name, msg))
        msgs = self.sim.commander.messages
        while msgs:
            severity, text = msgs.popleft()
            out.extend((None, m) for m in self.statustext(severity, text))
        return out

    def statustext(self, severity: int, text: str) -> list:
        """STATUSTEXT, in 50-character chunks with an id when longer (MAVLink 2)."""
        raw = text.encode("utf-8", errors="replace")
        if len(raw) <= STATUSTEXT_LEN:
            return [mav.MAVLink_statustext_message(severity, raw, 0, 0)]
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")
        return [mav.MAVLink_statustext_message(severity, c, self._text_id, k)
                for k, c in enumerate(chunks)]

    def _refuse(self, t: float, what: str, reason: str) -> None:
        self.counters[f"{what}_refused"] += 1
        last = self._last_refusal_text.get(reason, -math.inf)
        if t - last >= REFUSAL_TEXT_PERIOD:
            self._last_refusal_text[reason] = t
            n = self.counters[f"{what}_refused"]
            self.sim.commander.say(f"{what} refused ({n} so far): {reason}", 4)

    # ---- incoming ---------------------------------------------------------------------
    def handle(self, msg, link: str, t: float, wall: float) -> Out:
        """Act on one decoded message from ``link``; return the replies."""
        handler = _HANDLERS.get(msg.get_type())
        if handler is None:
            self.counters["ignored"] += 1
            return []
        self.counters["handled"] += 1
        try:
            return handler(self, msg, link, t, wall) or []
        except (ValueError, TypeError, OverflowError, IndexError) as exc:
            # a field the decoder accepted but that makes no sense here: drop the message
            self.counters["errors"] += 1
            self.events.append(f"dropped {msg.get_type()} from {link}: {exc}")
            return []

    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.cfg.sysid) and tc in (0, self.cfg.compid)

    def _ack(self, msg, command: int, result: int, link: str) -> Out:
        return [(link, mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))]

    # -- basic
    def on_ping(self, msg, link, t, wall):
        if msg.target_system != 0:
            return []  # a reply to someone's ping, not a request
        return [(link, mav.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                msg.get_srcComponent()))]

    def on_timesync(self, msg, link, t, wall):
        if msg.tc1 != 0:
            return []
        return [(link, mav.MAVLink_timesync_message(int(t * 1e9), msg.ts1))]

    # -- parameters
    def _param_value(self, name: str):
        store = self.sim.params
        value, ptype = pcodec.encode_value(name, store[name])
        return mav.MAVLink_param_value_message(name.encode(), value, ptype, len(store.names),
                                               store.names.index(name))

    def on_param_request_list(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        if t - self._last_param_list.get(link, -math.inf) < PARAM_LIST_PERIOD:
            self.counters["param_list_flood"] += 1
            return []
        self._last_param_list[link] = t
        return [(link, self._param_value(n)) for n in self.sim.params.names]

    def on_param_request_read(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        names = self.sim.params.names
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                return []
            return [(link, self._param_value(names[msg.param_index]))]
        name = pcodec.param_id(msg.param_id)
        if name not in self.sim.params:
            self.sim.commander.say(f"Parameter {name!r} not found", 4)
            return []
        return [(link, self._param_value(name))]

    def on_param_set(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        name = pcodec.param_id(msg.param_id)
        if name not in self.sim.params:
            self.sim.commander.say(f"Parameter {name!r} not found", 4)
            return []
        value = pcodec.decode_value(name, msg.param_value, msg.param_type)
        try:
            self.sim.params.set(name, value)
            self.counters["param_set"] += 1
            self.events.append(f"parameter {name} = {value:g}")
        except ParamError as exc:
            self.counters["param_refused"] += 1
            self.sim.commander.say(str(exc).replace("PARAM_SET: ", "Param refused: "), 3)
        return [(None, self._param_value(name))]  # echo on every link, as PX4

    # -- missions: there is none
    def on_mission_request_list(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        return [(link, mav.MAVLink_mission_count_message(
            msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type))]

    def on_mission_count(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        result = mav.MAV_MISSION_ACCEPTED if msg.count == 0 else mav.MAV_MISSION_UNSUPPORTED
        return [(link, mav.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), result, msg.mission_type))]

    def on_mission_clear_all(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        return [(link, mav.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), mav.MAV_MISSION_ACCEPTED,
            msg.mission_type))]

    def on_mission_request(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        return [(link, mav.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), mav.MAV_MISSION_INVALID_SEQUENCE,
            msg.mission_type))]

    # -- commands
    def on_command_long(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
             msg.param7]
        return self._command(msg, msg.command, p, link, t, wall, is_int=False)

    def on_command_int(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7,
             msg.z]
        return self._command(msg, msg.command, p, link, t, wall, is_int=True)

    def _command(self, msg, command: int, p: list[float], link, t, wall, is_int) -> Out:
        self.counters["commands"] += 1
        result, extra = run_command(self, command, p, link, t, wall)
        return self._ack(msg, command, result, link) + extra

    def on_set_mode(self, msg, link, t, wall):
        if msg.target_system not in (0, self.cfg.sysid):
            return []
        main = (msg.custom_mode >> 16) & 0xFF
        sub = (msg.custom_mode >> 24) & 0xFF
        set_mode(self, msg.base_mode, main, sub, t)
        return []

    # -- offboard set-points (a valid one is a keep-alive in every mode)
    def _offboard(self, sp, reason: str, t: float) -> None:
        if isinstance(sp, TrajectorySetpoint) and self.sim.setpoint_delay > 0:
            # the arena's transport chain (Wi-Fi, ROS, serial) modelled by --setpoint-delay:
            # the set-point reaches the commander that much later (checked on delivery)
            self.sim.send(sp)
            self.counters["setpoints_accepted"] += 1
            return
        if sp is None or not self.sim.commander.offboard_setpoint(t, sp):
            self._refuse(t, "Set-point", reason or "invalid set-point")
            return
        self.counters["setpoints_accepted"] += 1

    def on_set_position_target_local_ned(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        sp, reason = setpoints.position_target(
            msg.coordinate_frame, msg.type_mask, (msg.x, msg.y, msg.z),
            (msg.vx, msg.vy, msg.vz), (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate,
            self.sim.estimate.yaw)
        self._offboard(sp, reason, t)
        return []

    def on_set_position_target_global_int(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        frame = msg.coordinate_frame
        sp, reason = None, f"global frame {frame} not supported (use 5 or 6)"
        if frame in (mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            alt = msg.alt
            if frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
                alt += self.cfg.origin.alt_m - self.sim.commander.home[2]
            ned = self.cfg.origin.to_ned(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
            sp, reason = setpoints.position_target(
                setpoints.FRAME_LOCAL_NED, msg.type_mask, ned, (msg.vx, msg.vy, msg.vz),
                (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate, self.sim.estimate.yaw)
        self._offboard(sp, reason, t)
        return []

    def on_set_attitude_target(self, msg, link, t, wall):
        if not self._for_us(msg):
            return []
        sp, reason = setpoints.attitude_target(
            msg.type_mask, msg.q, (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate),
            msg.thrust, getattr(msg, "thrust_body", None))
        self._offboard(sp, reason, t)
        return []

    # -- external vision
    def _vision(self, sample, reason: str, t: float) -> None:
        if sample is None:
            self._refuse(t, "Vision", reason)
            return
        if not self._vision_external:
            self._vision_external = True
            self.sim.vision_enabled = False
            self.events.append("external vision received: in-process vision off")
        if self.sim.autopilot.on_position_fix(sample, "vision"):
            self.counters["vision_fused"] += 1
        else:
            self.counters["vision_not_fused"] += 1

    def on_vision_position_estimate(self, msg, link, t, wall):
        if self.cfg.vision == "internal":
            return []
        sample, reason = setpoints.vision_fix(t, (msg.x, msg.y, msg.z),
                                              euler=(msg.roll, msg.pitch, msg.yaw))
        latency = t - msg.usec * 1e-6  # usec carries the capture time (sim time)
        if 0.0 <= latency < 5.0:
            self.vision_latency.append(latency)
        self._vision(sample, reason, t)
        return []

    def on_odometry(self, msg, link, t, wall):
        if self.cfg.vision == "internal":
            return []
        if msg.estimator_type not in (setpoints.ESTIMATOR_VISION, setpoints.ESTIMATOR_VIO):
            self._refuse(t, "Odometry", f"estimator_type {msg.estimator_type} is not "
                         "VISION (2) or VIO (3)")
            return []
        if msg.frame_id not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_FRD):
            self._refuse(t, "Odometry", f"frame_id {msg.frame_id} not supported (1 or 20)")
            return []
        sample, reason = setpoints.vision_fix(t, (msg.x, msg.y, msg.z), q=msg.q)
        self._vision(sample, reason, t)
        return []

    def on_file_transfer_protocol(self, msg, link, t, wall):
        """MAVLink FTP is not emulated: NAK every request with FileNotFound (10), so that
        clients that try it first (MAVProxy's parameter download) fall back at once."""
        if msg.target_system not in (0, self.cfg.sysid):
            return []
        req = bytes(msg.payload)
        if len(req) < 12 or req[3] == 129:
            return []
        seq = (int.from_bytes(req[0:2], "little") + 1) & 0xFFFF
        nak = bytearray(251)
        nak[0:2] = seq.to_bytes(2, "little")
        nak[2] = req[2]  # session
        nak[3] = 129  # NAK
        nak[4] = 1  # size
        nak[5] = req[3]  # the request's opcode
        nak[12] = 10  # MAV_FTP_ERR_FILENOTFOUND
        return [(link, mav.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(nak)))]

    def on_setup_signing(self, msg, link, t, wall):
        # never accept, forward or log a key sent over the air: keys come from --signing-key
        self.counters["setup_signing_ignored"] += 1
        return []

    # ---- helpers for the command module -------------------------------------------------
    def _build(self, msg_id: int, t: float, wall: float):
        """A telemetry message, or None (and counted) if the state cannot be encoded,
        e.g. a NaN estimate in an integer field: telemetry never stops the autopilot."""
        try:
            return self.telemetry.build(msg_id, t, wall)
        except (ValueError, OverflowError, TypeError):
            self.counters[f"unencodable_{msg_id}"] += 1
            return None

    def send_message_now(self, msg_id: int, link: str, t: float, wall: float) -> Out:
        msg = self._build(msg_id, t, wall)
        return [] if msg is None else [(link, msg)]

    def home_amsl(self) -> float:
        return self.cfg.origin.alt_m - float(self.sim.commander.home[2])

    def target_from_geodetic(self, lat: float, lon: float, alt: float) -> np.ndarray:
        """NED target; NaN (or 0 for lat/lon, as PX4 treats an unset int) keeps a coordinate."""
        pos = np.full(3, math.nan)
        if math.isfinite(lat) and math.isfinite(lon) and not (lat == 0 and lon == 0):
            n, e, _ = self.cfg.origin.to_ned(lat, lon, self.cfg.origin.alt_m)
            pos[0], pos[1] = n, e
        if math.isfinite(alt):
            pos[2] = self.cfg.origin.alt_m - alt
        return pos


_HANDLERS = {
    "PING": Endpoint.on_ping,
    "TIMESYNC": Endpoint.on_timesync,
    "PARAM_REQUEST_LIST": Endpoint.on_param_request_list,
    "PARAM_REQUEST_READ": Endpoint.on_param_request_read,
    "PARAM_SET": Endpoint.on_param_set,
    "MISSION_REQUEST_LIST": Endpoint.on_mission_request_list,
    "MISSION_COUNT": Endpoint.on_mission_count,
    "MISSION_CLEAR_ALL": Endpoint.on_mission_clear_all,
    "MISSION_REQUEST_INT": Endpoint.on_mission_request,
    "MISSION_REQUEST": Endpoint.on_mission_request,
    "COMMAND_LONG": Endpoint.on_command_long,
    "COMMAND_INT": Endpoint.on_command_int,
    "SET_MODE": Endpoint.on_set_mode,
    "SET_POSITION_TARGET_LOCAL_NED": Endpoint.on_set_position_target_local_ned,
    "SET_POSITION_TARGET_GLOBAL_INT": Endpoint.on_set_position_target_global_int,
    "SET_ATTITUDE_TARGET": Endpoint.on_set_attitude_target,
    "VISION_POSITION_ESTIMATE": Endpoint.on_vision_position_estimate,
    "ODOMETRY": Endpoint.on_odometry,
    "SETUP_SIGNING": Endpoint.on_setup_signing,
    "FILE_TRANSFER_PROTOCOL": Endpoint.on_file_transfer_protocol,
}

__all__ = ["Endpoint", "EndpointConfig", "NavState"]

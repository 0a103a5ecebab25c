"""The MAVLink endpoint core: decoded messages in, actions on the simulation and replies
out. No sockets and no clocks: the shell passes sim time ``t`` and wall time ``wall``
(Unix seconds, only for SYSTEM_TIME) into every call and sends what comes back.

Replies go to the link a request came from; STATUSTEXT (the commander's refusals and
failsafes, and our own) go to every link. Semantics are PX4's, see ``docs/fcu_sim.md``.
The handlers are grouped by job: commands and mode changes here, the services that do not
fly the vehicle (ping, time sync, parameters, missions, FTP) in :mod:`.services`, the
offboard set-points and external vision in :mod:`.offboard`.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.mavlink import ftp, log_protocol, mission_protocol, modes, offboard, services
from fcu_sim.mavlink.commands import run_command, set_mode
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.mavlink.streams import StreamSchedule
from fcu_sim.mavlink.telemetry import TelemetryBuilder
from fcu_sim.ulog_recorder import FlightRecorder
from learnfly.px4 import NavState

STATUSTEXT_LEN = 50
REFUSAL_TEXT_PERIOD = 1.0  # s: at most one STATUSTEXT per refusal reason per second


@dataclass(frozen=True)
class EndpointConfig:
    sysid: int = 1
    compid: int = 1
    instance: int = 0
    origin: GeodeticOrigin = GeodeticOrigin()
    vision: str = "auto"  # "internal" | "mavlink" | "auto" (internal until MAVLink vision)
    log_dir: str | None = None  # onboard ULog files, one per arming; None: no onboard log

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
        self.missions = mission_protocol.MissionManager()
        self.telemetry.register(42, lambda t, wall: mission_protocol.mission_current(self, t))
        self.telemetry.register(modes.CURRENT_MODE_ID,
                                lambda t, wall: modes.current_mode(self.sim.commander))
        self.telemetry.register(397, lambda t, wall: services.component_metadata(self, t))
        self.ftp = ftp.FtpServer()
        log_dir = Path(config.log_dir) if config.log_dir is not None else None
        self.logs = log_protocol.LogServer(log_dir)
        self.recorder = FlightRecorder(log_dir) if log_dir is not None else None
        self.counters: Counter[str] = Counter()
        self._last_refusal_text: dict[str, float] = {}
        self.last_param_list: dict[str, float] = {}
        self._text_id = 0
        self.vision_external = config.vision == "mavlink"
        if self.vision_external:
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
        out.extend(self.missions.tick(self, t))
        out.extend(mission_protocol.mission_events(self, t, wall))
        out.extend(self.logs.tick(self))
        self._record(t, wall)
        msgs = self.sim.commander.messages
        while msgs:
            severity, text = msgs.popleft()
            if self.recorder is not None:
                self.recorder.text(t, severity, text)
            out.extend((None, m) for m in self.statustext(severity, text))
        return out

    def _record(self, t: float, wall: float) -> None:
        """The onboard log; a log that cannot be written (disk full, no permission) is
        given up with one event, never stops the autopilot."""
        if self.recorder is None:
            return
        try:
            self.recorder.update(self.sim, t, wall)
        except OSError as exc:
            self.recorder.close()
            self.recorder = None
            self.events.append(f"onboard log stopped: {exc}")

    def sync_log(self, t: float, wall: float) -> None:
        """Bring the onboard log up to the commander's state now, its file flushed."""
        self._record(t, wall)
        if self.recorder is not None:
            self.recorder.flush()

    def close(self) -> None:
        """Close the onboard log being written (the shell's exit)."""
        if self.recorder is not None:
            self.recorder.close()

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

    def refuse(self, t: float, what: str, reason: str) -> None:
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

    def for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.cfg.sysid) and tc in (0, self.cfg.compid)

    def _ack(self, msg, command: int, result: int, link: str) -> Out:
        return [(link, mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))]

    # -- commands
    def on_command_long(self, msg, link, t, wall):
        if not self.for_us(msg):
            return []
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
             msg.param7]
        return self._command(msg, msg.command, p, link, t, wall, is_int=False)

    def on_command_int(self, msg, link, t, wall):
        if not self.for_us(msg):
            return []
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7,
             msg.z]
        return self._command(msg, msg.command, p, link, t, wall, is_int=True)

    def _command(self, msg, command: int, p: list[float], link, t, wall, is_int) -> Out:
        self.counters["commands"] += 1
        armed = self.sim.commander.armed
        result, extra = run_command(self, command, p, link, t, wall)
        if self.sim.commander.armed != armed:  # the onboard log opens / closes before the
            self._record(t, wall)  # ACK: a client's next request (a re-arm, a log list) sees it
        return self._ack(msg, command, result, link) + extra

    def on_set_mode(self, msg, link, t, wall):
        if msg.target_system not in (0, self.cfg.sysid):
            return []
        main = (msg.custom_mode >> 16) & 0xFF
        sub = (msg.custom_mode >> 24) & 0xFF
        set_mode(self, msg.base_mode, main, sub, t)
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

    def reboot(self, t: float) -> None:
        """PREFLIGHT_REBOOT_SHUTDOWN on the ground: the commander starts afresh (disarmed,
        default mode, home where the vehicle stands), the streams return to their default
        rates; parameters and the stored mission, fence and rally plans persist (PX4 keeps
        them in its parameter file and dataman)."""
        cmd = self.sim.commander
        fence, rally, mission = cmd.geofence, cmd.rally_points, cmd.mission
        est = self.sim.estimate
        home = np.array(est.position, dtype=float) if est.position_valid else cmd.home
        cmd.__init__(cmd.params, cmd.outer_hz, home, fence)
        cmd.rally_points, cmd.mission = rally, mission
        if mission is not None:
            mission.set_current(0)
        self.schedules = {name: StreamSchedule(s.kind) for name, s in self.schedules.items()}
        self.events.append(f"reboot at t = {t:.3f} s")
        cmd.say("Reboot: vehicle re-initialised", 6)

    @property
    def origin(self) -> GeodeticOrigin:
        """The geodetic origin of the local frame (``cfg.origin`` until
        SET_GPS_GLOBAL_ORIGIN)."""
        return self.telemetry.origin

    def set_origin(self, origin: GeodeticOrigin) -> None:
        self.telemetry.origin = origin

    def home_amsl(self) -> float:
        return self.origin.alt_m - float(self.sim.commander.home[2])

    def target_from_geodetic(self, lat: float, lon: float, alt: float) -> np.ndarray:
        """NED target; NaN (or 0 for lat/lon, as PX4 treats an unset int) keeps a coordinate."""
        pos = np.full(3, math.nan)
        if math.isfinite(lat) and math.isfinite(lon) and not (lat == 0 and lon == 0):
            n, e, _ = self.origin.to_ned(lat, lon, self.origin.alt_m)
            pos[0], pos[1] = n, e
        if math.isfinite(alt):
            pos[2] = self.origin.alt_m - alt
        return pos


_HANDLERS = {
    **services.HANDLERS,
    **mission_protocol.HANDLERS,
    **log_protocol.HANDLERS,
    **offboard.HANDLERS,
    "FILE_TRANSFER_PROTOCOL": ftp.on_file_transfer_protocol,
    "COMMAND_LONG": Endpoint.on_command_long,
    "COMMAND_INT": Endpoint.on_command_int,
    "SET_MODE": Endpoint.on_set_mode,
}

__all__ = ["Endpoint", "EndpointConfig", "NavState"]

"""COMMAND_LONG / COMMAND_INT handling: PX4's answers (``docs/fcu_sim.md``).

:func:`run_command` returns ``(MAV_RESULT, extra messages)``; the endpoint sends the
COMMAND_ACK first. Params arrive as a list of seven floats (for COMMAND_INT, x and y are
already degrees and z metres).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.mavlink import commands_more, modes
from fcu_sim.mavlink.streams import UNCONFIGURABLE
from learnfly.px4 import NavState

FORCE_MAGIC = 21196  # param2 of COMPONENT_ARM_DISARM that forces it
ACCEPTED = mav.MAV_RESULT_ACCEPTED
TEMP_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mav.MAV_RESULT_DENIED
UNSUPPORTED = mav.MAV_RESULT_UNSUPPORTED
FAILED = mav.MAV_RESULT_FAILED
MAX_TAKEOFF_HEIGHT = 1000.0  # m above home: a higher NAV_TAKEOFF target is a client error
TAKEOFF_RAISE_QUIET = 0.1  # m: PX4 raises a low take-off altitude silently within 10 cm


def _ok(accepted: bool) -> int:
    return ACCEPTED if accepted else TEMP_REJECTED


def set_mode(ep, base_mode: float, main: float, sub: float, t: float) -> int:
    """DO_SET_MODE / SET_MODE with PX4 custom modes (``main << 16 | sub << 24``)."""
    if not math.isfinite(base_mode) or not int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        ep.sim.commander.say("Mode change denied: only PX4 custom modes are supported", 3)
        return DENIED
    if not (math.isfinite(main) and math.isfinite(sub)):
        return DENIED
    mode = NavState.from_main_sub(int(main), int(sub))
    cmd = ep.sim.commander
    if mode is None:
        cmd.say(f"Mode change denied: unknown mode {int(main)}/{int(sub)}", 3)
        return DENIED
    if mode == NavState.AUTO_LAND:
        return _ok(cmd.land(t)[0])
    if mode == NavState.AUTO_TAKEOFF:
        return _ok(cmd.takeoff(t)[0])
    return _ok(cmd.set_mode(mode, t)[0])


def takeoff_height(ep, alt_amsl: float) -> float:
    """NAV_TAKEOFF param7 (m AMSL) -> height above home; NaN -> NaN (``MIS_TAKEOFF_ALT``).

    As PX4's navigator (``Takeoff::set_takeoff_position``): a target below the current
    altitude + ``MIS_TAKEOFF_ALT`` is raised to it ("Using minimum takeoff altitude"),
    never refused; so MAVProxy's ``takeoff 2`` (2 m AMSL) climbs ``MIS_TAKEOFF_ALT``.
    """
    if not math.isfinite(alt_amsl):
        return math.nan
    cmd = ep.sim.commander
    min_alt = float(cmd.params["MIS_TAKEOFF_ALT"])
    current = float(cmd.home[2] - ep.sim.estimate.position[2])  # height above home
    if not math.isfinite(current):
        return math.nan
    height = alt_amsl - ep.home_amsl()
    if height < current + min_alt:
        if height < current + min_alt - TAKEOFF_RAISE_QUIET:
            cmd.say(f"Using minimum takeoff altitude: {min_alt:.2f} m", 2)
        height = current + min_alt
    return height


def run_command(ep, command: int, p: list[float], link: str, t: float, wall: float):
    cmd = ep.sim.commander
    if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
        force = math.isfinite(p[1]) and round(p[1]) == FORCE_MAGIC
        if p[0] == 1.0:
            return _ok(cmd.arm(t, force)[0]), []
        if p[0] == 0.0:
            return _ok(cmd.disarm(t, force, reason="" if not force else "forced")[0]), []
        return DENIED, []
    if command == mav.MAV_CMD_NAV_TAKEOFF:
        height = takeoff_height(ep, p[6])
        if height >= MAX_TAKEOFF_HEIGHT:
            cmd.say(f"Takeoff denied: altitude {p[6]:.1f} m AMSL is {height:.0f} m above home", 3)
            return DENIED, []
        return _ok(cmd.takeoff(t, height)[0]), []
    if command == mav.MAV_CMD_NAV_LAND:
        cmd.land(t)
        return ACCEPTED, []  # PX4: always accepted
    if command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return _ok(cmd.set_mode(NavState.AUTO_RTL, t)[0]), []
    if command == mav.MAV_CMD_NAV_LOITER_UNLIM:
        return _ok(cmd.set_mode(NavState.AUTO_LOITER, t)[0]), []
    if command == mav.MAV_CMD_DO_SET_MODE:
        return set_mode(ep, p[0], p[1], p[2], t), []
    if command == mav.MAV_CMD_MISSION_START:
        ex = cmd.mission
        if ex is None:
            cmd.say("Mission start denied: no mission", 3)
            return DENIED, []
        first = int(p[0]) if math.isfinite(p[0]) and p[0] > 0 else ex.current
        if first != ex.current and not ex.set_current(first):
            return DENIED, []
        return _ok(cmd.set_mode(NavState.AUTO_MISSION, t)[0]), []
    if command == mav.MAV_CMD_DO_CHANGE_SPEED:  # param2 m/s: the auto modes' cruise speed
        if not (math.isfinite(p[1]) and p[1] > 0):
            return DENIED, []
        cmd.cruise = float(p[1])
        if cmd.mission is not None:
            cmd.mission.cruise = float(p[1])
        return ACCEPTED, []
    if command == mav.MAV_CMD_DO_REPOSITION:
        target = ep.target_from_geodetic(p[4], p[5], p[6])
        full = np.where(np.isfinite(target), target, ep.sim.estimate.position)
        if cmd.fence_active() and not cmd.inside_fence(full):  # PX4 navigator: not flown
            cmd.say("Reposition is outside geofence", 2)
            return DENIED, []
        yaw = math.radians(p[3]) if math.isfinite(p[3]) else math.nan
        ok, reason = cmd.reposition(t, target, yaw)
        if not ok:
            cmd.say(f"Reposition denied: {reason}", 3)
        return _ok(ok), []
    if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
        msg_id, interval = p[0], p[1]
        if math.isfinite(msg_id) and int(msg_id) in UNCONFIGURABLE:
            return FAILED, []  # PX4: the heartbeat interval cannot be changed nor turned off
        if not (math.isfinite(msg_id) and math.isfinite(interval)) or \
                not ep.telemetry.known(int(msg_id)) or msg_id in (148, 300, 397):
            return UNSUPPORTED, []
        sched = ep.schedules[link]
        return (ACCEPTED if sched.set_interval(int(msg_id), interval, t) else DENIED), []
    if command == mav.MAV_CMD_GET_MESSAGE_INTERVAL:
        if not math.isfinite(p[0]) or not ep.telemetry.known(int(p[0])):
            return UNSUPPORTED, []
        sched = ep.schedules[link]
        msg = mav.MAVLink_message_interval_message(int(p[0]), sched.interval_us(int(p[0])))
        return ACCEPTED, [(link, msg)]
    if command == mav.MAV_CMD_REQUEST_MESSAGE:
        if math.isfinite(p[0]) and int(p[0]) == modes.AVAILABLE_MODES_ID:
            out = modes.available_modes(int(p[1]) if math.isfinite(p[1]) else 0)
            return (ACCEPTED if out else DENIED), [(link, m) for m in out]
        if not math.isfinite(p[0]) or not ep.telemetry.known(int(p[0])):
            return UNSUPPORTED, []
        return ACCEPTED, ep.send_message_now(int(p[0]), link, t, wall)
    if command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return ACCEPTED, ep.send_message_now(148, link, t, wall)
    if command == mav.MAV_CMD_REQUEST_PROTOCOL_VERSION:
        return ACCEPTED, ep.send_message_now(300, link, t, wall)
    more = commands_more.run(ep, command, p, link, t, wall)
    return (UNSUPPORTED, []) if more is None else more

"""The second wave of COMMAND_LONG / COMMAND_INT answers, as PX4 v1.14's commander and
navigator give them: DO_SET_HOME, DO_ORBIT, PREFLIGHT_REBOOT_SHUTDOWN,
DO_FLIGHTTERMINATION, DO_MOTOR_TEST / ACTUATOR_TEST. :func:`run` returns
``(MAV_RESULT, extra messages)`` or None for a command it does not handle.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.orbit import Orbit
from learnfly.px4 import LandedState

ACCEPTED = mav.MAV_RESULT_ACCEPTED
TEMP_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mav.MAV_RESULT_DENIED
UNSUPPORTED = mav.MAV_RESULT_UNSUPPORTED
ORBIT_CHECK_POINTS = 72  # points of an orbit's circle checked against the fence


def run(ep, command: int, p: list[float], link: str, t: float, wall: float):
    handler = _HANDLERS.get(command)
    return None if handler is None else handler(ep, p, link, t, wall)


def _set_home(ep, p, link, t, wall):
    """param1 = 1: the current position; else lat / lon / alt (param5-7). HOME_POSITION
    follows on every link."""
    cmd = ep.sim.commander
    if math.isfinite(p[0]) and p[0] > 0.5:
        if not ep.sim.estimate.position_valid:
            return DENIED, []
        home = np.array(ep.sim.estimate.position, dtype=float)
    else:
        if not all(math.isfinite(x) for x in p[4:7]) or not (-90 <= p[4] <= 90
                                                               and -180 <= p[5] <= 180):
            return DENIED, []
        home = np.array(ep.origin.to_ned(p[4], p[5], p[6]), dtype=float)
        if not np.all(np.isfinite(home)):
            return DENIED, []
    cmd.home = home
    cmd.say("Home position set", 6)
    return ACCEPTED, [(None, ep.telemetry.build(242, t, wall))]


def _orbit(ep, p, link, t, wall):
    """param1 radius (m, > 0 clockwise), param2 speed, param3 yaw behaviour, param5-7 the
    centre (NaN / 0: the current position) and altitude (NaN: the current one)."""
    cmd = ep.sim.commander
    est = ep.sim.estimate
    pos = np.asarray(est.position, dtype=float)
    radius = p[0] if math.isfinite(p[0]) and p[0] != 0 else 1.0
    target = ep.target_from_geodetic(p[4], p[5], p[6])
    center = np.where(np.isfinite(target), target, pos)
    if not np.all(np.isfinite(center)):
        return DENIED, []
    yaw_b = int(p[2]) if math.isfinite(p[2]) and 0 <= p[2] <= 4 else 0
    o = Orbit.make(center[:2], radius, p[1], center[2], yaw_b, float(est.yaw),
                   float(cmd.params["MPC_ACC_HOR"]))
    if cmd.fence_active():
        a = np.linspace(0, 2 * np.pi, ORBIT_CHECK_POINTS, endpoint=False)
        ring = [np.array([*(o.center + abs(o.radius) * np.array([math.cos(x), math.sin(x)])),
                          o.z]) for x in a]
        if not all(cmd.inside_fence(q) for q in ring):
            cmd.say("Orbit is outside geofence", 2)
            return DENIED, []
    ok, reason = cmd.orbit(t, o)
    if not ok:
        cmd.say(f"Orbit denied: {reason}", 3)
        return TEMP_REJECTED, []
    return ACCEPTED, []


def _reboot(ep, p, link, t, wall):
    """param1 (autopilot): 1 reboot, re-initialised on the ground; 2 shutdown and 3
    bootloader are not emulated; refused while armed (PX4: TEMPORARILY_REJECTED)."""
    cmd = ep.sim.commander
    action = int(p[0]) if math.isfinite(p[0]) else 0
    if action == 0:
        return ACCEPTED, []  # "do nothing for autopilot" (a companion reboot, for instance)
    if cmd.armed:
        cmd.say("Reboot denied: vehicle armed", 3)
        return TEMP_REJECTED, []
    if action != 1:
        cmd.say("Shutdown is not emulated: stop fcu-sim instead", 4)
        return UNSUPPORTED, []
    ep.reboot(t)
    return ACCEPTED, []


def _terminate(ep, p, link, t, wall):
    """param1 > 0.5: flight termination, the motors stop at once (PX4 v1.14, armed or
    not; the vehicle falls)."""
    cmd = ep.sim.commander
    if not (math.isfinite(p[0]) and p[0] > 0.5):
        return ACCEPTED, []  # termination off: nothing is latched here
    cmd.say("Flight termination active", 2)
    cmd.disarm(t, force=True, reason="flight termination")
    ep.counters["flight_terminations"] += 1
    return ACCEPTED, []


def _motor_test(ep, p, link, t, wall):
    """DO_MOTOR_TEST / ACTUATOR_TEST: refused armed or with ``COM_MOT_TEST_EN`` = 0 (as
    PX4); accepted on the ground and counted, but not spun: the simulated motors stay
    off while disarmed."""
    cmd = ep.sim.commander
    if cmd.armed or int(cmd.params["COM_MOT_TEST_EN"]) != 1 or \
            cmd.landed_state != LandedState.ON_GROUND:
        cmd.say("Motor test denied: " + ("armed" if cmd.armed else "disabled"), 3)
        return DENIED, []
    ep.counters["motor_tests"] += 1
    return ACCEPTED, []


_HANDLERS = {
    mav.MAV_CMD_DO_SET_HOME: _set_home,
    mav.MAV_CMD_DO_ORBIT: _orbit,
    mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
    mav.MAV_CMD_DO_FLIGHTTERMINATION: _terminate,
    mav.MAV_CMD_DO_MOTOR_TEST: _motor_test,
    310: _motor_test,  # MAV_CMD_ACTUATOR_TEST
}

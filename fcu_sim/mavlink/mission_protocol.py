"""The MAVLink mission protocol (missions, fence, rally) as PX4's ``MavlinkMissionManager``.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT for each seq in turn -> MISSION_ITEM_INT ->
MISSION_ACK. A request is re-sent every ``RETRY_S`` without the item, and the transfer is
abandoned after ``TIMEOUT_S`` without progress (PX4's 250 ms and 5 s, STATUSTEXT
"Operation timeout"); the plan in use stays until a transfer completes. A duplicate of the
previous item is ignored, another seq ends the transfer with INVALID_SEQUENCE; an item
that cannot be flown ends it with the reason (UNSUPPORTED, UNSUPPORTED_FRAME,
INVALID_PARAM5_X ...). Download: MISSION_REQUEST_LIST -> MISSION_COUNT, then
MISSION_REQUEST_INT / MISSION_REQUEST -> MISSION_ITEM_INT / MISSION_ITEM. MISSION_CLEAR_ALL,
MISSION_SET_CURRENT -> MISSION_CURRENT. Legacy float MISSION_ITEM is accepted too.

A mission (type 0) becomes the commander's :class:`fcu_sim.mission.MissionExecutor` with
positions in local NED (the endpoint's geodetic origin; relative altitudes above home).
A fence (type 1: polygon vertices and circles, inclusion and exclusion) becomes the
commander's geofence (:class:`fcu_sim.fence_zones.ZoneFence`, inside the arena box if the
vehicle has one; an empty fence restores the box alone); rally points (type 2) become the
commander's ``rally_points``, where AUTO.RTL may return (the closest of home and them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.fence_zones import Zone, ZoneFence
from fcu_sim.mission import (
    CHANGE_SPEED,
    LAND,
    LOITER_TIME,
    MISSION_COMMANDS,
    TAKEOFF,
    MissionExecutor,
    Step,
)
from learnfly.px4 import NavState

if TYPE_CHECKING:
    from fcu_sim.mavlink.endpoint import Endpoint, Out

RETRY_S = 0.25  # s: re-send MISSION_REQUEST_INT (PX4 MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT)
TIMEOUT_S = 5.0  # s: give up a transfer (PX4 MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT)
MAX_ITEMS = 500
MAX_DISTANCE_M = 10_000.0  # a mission position farther from the origin is refused
GLOBAL_FRAMES = {0: False, 5: False, 3: True, 6: True}  # frame -> altitude relative to home
FENCE_COMMANDS = (5001, 5002, 5003, 5004)  # polygon incl./excl. vertex, circle incl./excl.
RALLY_COMMANDS = (5100,)
ALLOWED = {0: MISSION_COMMANDS, 1: FENCE_COMMANDS, 2: RALLY_COMMANDS}


@dataclass
class Transfer:
    """An upload in progress."""

    mission_type: int
    count: int
    partner: tuple[int, int]
    link: str
    items: list = field(default_factory=list)
    last_progress: float = 0.0
    last_request: float = 0.0


class MissionManager:
    """Stored plans (MISSION_ITEM_INT messages by type) and the upload in progress."""

    def __init__(self):
        self.plans: dict[int, list] = {0: [], 1: [], 2: []}
        self.transfer: Transfer | None = None

    def tick(self, ep: Endpoint, t: float) -> Out:
        """Retries and the transfer timeout."""
        tr = self.transfer
        if tr is None:
            return []
        if t - tr.last_progress > TIMEOUT_S:
            self.transfer = None
            ep.sim.commander.say("Mission upload: operation timeout", 4)
            return []
        if t - tr.last_request >= RETRY_S:
            tr.last_request = t
            return [(tr.link, _request(tr, len(tr.items)))]
        return []


def _request(tr: Transfer, seq: int):
    return mav.MAVLink_mission_request_int_message(*tr.partner, seq, tr.mission_type)


def _ack(msg, result: int, mission_type: int):
    return mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result,
                                           mission_type)


def _as_int_item(msg):
    """A float MISSION_ITEM as a MISSION_ITEM_INT (x, y in 1e-7 deg for global frames)."""
    if msg.get_type() == "MISSION_ITEM_INT":
        return msg
    scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1.0
    return mav.MAVLink_mission_item_int_message(
        msg.target_system, msg.target_component, msg.seq, msg.frame, msg.command, msg.current,
        msg.autocontinue, msg.param1, msg.param2, msg.param3, msg.param4,
        round(msg.x * scale) if math.isfinite(msg.x) else 0,
        round(msg.y * scale) if math.isfinite(msg.y) else 0, msg.z, msg.mission_type)


def check_item(item, mission_type: int, origin) -> int:
    """MAV_MISSION_RESULT for one item (ACCEPTED if it can be stored and flown)."""
    if item.command not in ALLOWED.get(mission_type, ()):
        return mav.MAV_MISSION_UNSUPPORTED
    if item.command == CHANGE_SPEED:
        return mav.MAV_MISSION_ACCEPTED
    if item.command in (5001, 5002) and not (math.isfinite(item.param1)
                                             and round(item.param1) >= 3):
        return mav.MAV_MISSION_INVALID_PARAM1  # a polygon has at least 3 vertices
    if item.command in (5003, 5004) and not (math.isfinite(item.param1) and item.param1 > 0):
        return mav.MAV_MISSION_INVALID_PARAM1  # a circle's radius, m
    if item.frame not in GLOBAL_FRAMES and not (item.frame == 2 and item.command == 20):
        return mav.MAV_MISSION_UNSUPPORTED_FRAME
    if item.frame == 2:
        return mav.MAV_MISSION_ACCEPTED
    lat, lon = item.x * 1e-7, item.y * 1e-7
    if not -90 <= lat <= 90:
        return mav.MAV_MISSION_INVALID_PARAM5_X
    if not -180 <= lon <= 180:
        return mav.MAV_MISSION_INVALID_PARAM6_Y
    if not (lat == 0 and lon == 0):
        n, e, _ = origin.to_ned(lat, lon, origin.alt_m)
        if math.hypot(n, e) > MAX_DISTANCE_M:
            return mav.MAV_MISSION_INVALID_PARAM5_X
    if not math.isfinite(item.z) and item.command not in (LAND, TAKEOFF):
        return mav.MAV_MISSION_INVALID_PARAM7
    return mav.MAV_MISSION_ACCEPTED


def to_step(item, origin) -> Step:
    """One MISSION_ITEM_INT as a :class:`Step` (NED about ``origin``; for a relative frame
    ``position[2]`` is the NED offset from home, resolved when flown)."""
    pos = np.full(3, math.nan)
    if item.frame in GLOBAL_FRAMES and not (item.x == 0 and item.y == 0):
        n, e, _ = origin.to_ned(item.x * 1e-7, item.y * 1e-7, origin.alt_m)
        pos[0], pos[1] = n, e
    relative = GLOBAL_FRAMES.get(item.frame, False)
    if item.frame in GLOBAL_FRAMES and math.isfinite(item.z):
        pos[2] = -item.z if relative else origin.alt_m - item.z
    yaw = math.radians(item.param4) if math.isfinite(item.param4) and \
        item.command in (16, LAND) else math.nan
    hold = item.param1 if item.command in (16, LOITER_TIME) and math.isfinite(item.param1) \
        else 0.0
    accept = item.param2 if item.command == 16 and math.isfinite(item.param2) else 0.0
    speed = item.param2 if item.command == CHANGE_SPEED else math.nan
    return Step(item.seq, item.command, pos, yaw, accept, max(hold, 0.0), speed, relative)


def fence_zones(items: list, origin) -> tuple[Zone, ...]:
    """Fence items as zones in local NE: consecutive vertices of one polygon (param1 =
    the vertex count), circles (param1 = radius). ValueError names an inconsistent one."""
    zones, k = [], 0
    while k < len(items):
        it = items[k]
        ne = origin.to_ned(it.x * 1e-7, it.y * 1e-7, origin.alt_m)[:2]
        if it.command in (5003, 5004):
            zones.append(Zone(it.command == 5003, center=tuple(ne), radius=float(it.param1)))
            k += 1
            continue
        n = round(it.param1)
        group = items[k:k + n]
        if len(group) < n or any(g.command != it.command or round(g.param1) != n
                                 for g in group):
            raise ValueError(f"fence polygon at item {k}: expected {n} vertices of command "
                             f"{it.command}")
        vertices = tuple(tuple(origin.to_ned(g.x * 1e-7, g.y * 1e-7, origin.alt_m)[:2])
                         for g in group)
        zones.append(Zone(it.command == 5001, vertices))
        k += n
    return tuple(zones)


def _install_fence(ep: Endpoint, items: list) -> None:
    """The fence the commander enforces: the arena box, narrowed by the uploaded zones."""
    cmd = ep.sim.commander
    base = cmd.geofence.base if isinstance(cmd.geofence, ZoneFence) else cmd.geofence
    zones = fence_zones(items, ep.origin)
    cmd.geofence = ZoneFence(zones, base) if zones else base
    if zones:
        cmd.say(f"Geofence: {len(zones)} zones in use", 6)


def _commit(ep: Endpoint, mission_type: int, items: list) -> None:
    mm = ep.missions
    mm.plans[mission_type] = items
    kinds = {0: "mission", 1: "fence", 2: "rally"}
    ep.events.append(f"{kinds[mission_type]} of {len(items)} items: "
                     + " ".join(str(i.command) for i in items))
    cmd = ep.sim.commander
    if mission_type == 1:
        _install_fence(ep, items)
        return
    if mission_type == 2:
        cmd.rally_points = [np.array(ep.origin.to_ned(i.x * 1e-7, i.y * 1e-7, ep.origin.alt_m))
                            for i in items]
        return
    steps = [to_step(i, ep.origin) for i in items]
    outside = _outside_fence(steps, cmd)
    if outside is not None:  # PX4's feasibility check: stored, but cannot be started
        cmd.say(f"Mission rejected: geofence violation for waypoint {outside}", 2)
        steps = []
    cmd.mission = MissionExecutor(steps) if steps else None
    if cmd.nav_state == NavState.AUTO_MISSION and cmd.mission is None:
        cmd.set_mode(NavState.AUTO_LOITER, 0.0)


def _outside_fence(steps: list[Step], cmd) -> int | None:
    """The seq of the first item whose position is outside the geofence, if any."""
    if not cmd.fence_active():
        return None
    for s in steps:
        if np.all(np.isnan(s.position)):
            continue
        p = np.where(np.isfinite(s.position), s.position, cmd.home)
        if s.relative and math.isfinite(s.position[2]):
            p[2] = cmd.home[2] + s.position[2]
        if not cmd.inside_fence(p):
            return s.seq
    return None


# ---- handlers ---------------------------------------------------------------------------
def on_mission_count(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """Start an upload (count 0 clears the plan)."""
    if not ep.for_us(msg):
        return []
    mt = msg.mission_type
    if mt not in ALLOWED:
        return [(link, _ack(msg, mav.MAV_MISSION_UNSUPPORTED, mt))]
    if msg.count > MAX_ITEMS:
        return [(link, _ack(msg, mav.MAV_MISSION_NO_SPACE, mt))]
    if msg.count == 0:
        ep.missions.transfer = None
        _commit(ep, mt, [])
        return [(link, _ack(msg, mav.MAV_MISSION_ACCEPTED, mt))]
    tr = Transfer(mt, msg.count, (msg.get_srcSystem(), msg.get_srcComponent()), link,
                  last_progress=t, last_request=t)
    ep.missions.transfer = tr
    return [(link, _request(tr, 0))]


def on_mission_item(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """MISSION_ITEM_INT (or MISSION_ITEM) of the upload in progress."""
    if not ep.for_us(msg):
        return []
    tr = ep.missions.transfer
    if tr is None or msg.mission_type != tr.mission_type:
        return [(link, _ack(msg, mav.MAV_MISSION_DENIED, msg.mission_type))]
    expected = len(tr.items)
    if msg.seq == expected - 1:
        return []  # a duplicate of the previous item (our request crossed it)
    if msg.seq != expected:
        ep.missions.transfer = None
        return [(link, _ack(msg, mav.MAV_MISSION_INVALID_SEQUENCE, tr.mission_type))]
    item = _as_int_item(msg)
    result = check_item(item, tr.mission_type, ep.origin)
    if result != mav.MAV_MISSION_ACCEPTED:
        ep.missions.transfer = None
        ep.sim.commander.say(f"Mission item {msg.seq} rejected (MAV_MISSION_RESULT {result})", 3)
        return [(link, _ack(msg, result, tr.mission_type))]
    tr.items.append(item)
    tr.last_progress = tr.last_request = t
    if len(tr.items) < tr.count:
        return [(link, _request(tr, len(tr.items)))]
    ep.missions.transfer = None
    if tr.mission_type == 1:
        try:
            fence_zones(tr.items, ep.origin)
        except ValueError as exc:  # PX4: the plan is refused whole, the old one stays
            ep.sim.commander.say(f"Geofence upload rejected: {exc}", 3)
            return [(link, _ack(msg, mav.MAV_MISSION_ERROR, 1))]
    _commit(ep, tr.mission_type, tr.items)
    return [(link, _ack(msg, mav.MAV_MISSION_ACCEPTED, tr.mission_type))]


def on_mission_request_list(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    if not ep.for_us(msg):
        return []
    n = len(ep.missions.plans.get(msg.mission_type, []))
    return [(link, mav.MAVLink_mission_count_message(
        msg.get_srcSystem(), msg.get_srcComponent(), n, msg.mission_type))]


def on_mission_request(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """One stored item: MISSION_ITEM_INT for REQUEST_INT, MISSION_ITEM for REQUEST."""
    if not ep.for_us(msg):
        return []
    plan = ep.missions.plans.get(msg.mission_type, [])
    if not 0 <= msg.seq < len(plan):
        return [(link, _ack(msg, mav.MAV_MISSION_INVALID_SEQUENCE, msg.mission_type))]
    i = plan[msg.seq]
    ex = ep.sim.commander.mission
    current = int(msg.mission_type == 0 and ex is not None and ex.current == msg.seq)
    src = (msg.get_srcSystem(), msg.get_srcComponent())
    if msg.get_type() == "MISSION_REQUEST_INT":
        out = mav.MAVLink_mission_item_int_message(
            *src, i.seq, i.frame, i.command, current, i.autocontinue, i.param1, i.param2,
            i.param3, i.param4, i.x, i.y, i.z, i.mission_type)
    else:
        scale = 1e-7 if i.frame in GLOBAL_FRAMES else 1.0
        out = mav.MAVLink_mission_item_message(
            *src, i.seq, i.frame, i.command, current, i.autocontinue, i.param1, i.param2,
            i.param3, i.param4, i.x * scale, i.y * scale, i.z, i.mission_type)
    return [(link, out)]


def on_mission_ack(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    return []  # the end of a download: nothing to do


def on_mission_clear_all(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    if not ep.for_us(msg):
        return []
    mt = msg.mission_type
    types = (0, 1, 2) if mt == mav.MAV_MISSION_TYPE_ALL else (mt,)
    for k in types:
        if k in ALLOWED:
            _commit(ep, k, [])
    return [(link, _ack(msg, mav.MAV_MISSION_ACCEPTED, mt))]


def on_mission_set_current(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    if msg.target_system not in (0, ep.cfg.sysid):
        return []
    ex = ep.sim.commander.mission
    if ex is None or not ex.set_current(msg.seq):
        ep.sim.commander.say(f"Mission set current {msg.seq} rejected: no such item", 3)
        return []
    return [(None, ep.telemetry.build(42, t, wall))]


def mission_events(ep: Endpoint, t: float, wall: float) -> Out:
    """MISSION_ITEM_REACHED for each reached item, then MISSION_CURRENT, on every link."""
    ex = ep.sim.commander.mission
    if ex is None or not ex.reached:
        return []
    out: Out = []
    while ex.reached:
        out.append((None, mav.MAVLink_mission_item_reached_message(ex.reached.popleft())))
    return out + [(None, ep.telemetry.build(42, t, wall))]


def mission_current(ep: Endpoint, t: float):
    """MISSION_CURRENT (seq, total, MISSION_STATE)."""
    ex = ep.sim.commander.mission
    total = len(ep.missions.plans[0])
    if ex is None:
        return mav.MAVLink_mission_current_message(0, total, mav.MISSION_STATE_NO_MISSION, 0)
    if ex.finished:
        state = mav.MISSION_STATE_COMPLETE
    elif ep.sim.commander.nav_state == NavState.AUTO_MISSION:
        state = mav.MISSION_STATE_ACTIVE
    else:
        state = mav.MISSION_STATE_NOT_STARTED if ex.current == 0 else mav.MISSION_STATE_PAUSED
    return mav.MAVLink_mission_current_message(min(ex.current, max(total - 1, 0)), total,
                                               state, 0)


HANDLERS = {
    "MISSION_COUNT": on_mission_count,
    "MISSION_ITEM_INT": on_mission_item,
    "MISSION_ITEM": on_mission_item,
    "MISSION_REQUEST_LIST": on_mission_request_list,
    "MISSION_REQUEST_INT": on_mission_request,
    "MISSION_REQUEST": on_mission_request,
    "MISSION_ACK": on_mission_ack,
    "MISSION_CLEAR_ALL": on_mission_clear_all,
    "MISSION_SET_CURRENT": on_mission_set_current,
}

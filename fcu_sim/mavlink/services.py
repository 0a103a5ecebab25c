"""The endpoint's MAVLink services that do not fly the vehicle: PING and TIMESYNC, the
parameter protocol, COMPONENT_METADATA, SET_GPS_GLOBAL_ORIGIN and SETUP_SIGNING
(ignored); the mission protocol is :mod:`.mission_protocol`, MAVLink FTP :mod:`.ftp`, the
log protocol :mod:`.log_protocol`. Handlers of
:class:`fcu_sim.mavlink.endpoint.Endpoint`: ``handler(ep, msg, link, t, wall) -> Out``,
PX4's rules (``docs/fcu_sim.md``).
"""

from __future__ import annotations

import math
import zlib
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from fcu_sim.mavlink import ftp
from fcu_sim.mavlink import params as pcodec
from fcu_sim.mavlink.extra_messages import ComponentMetadataMessage
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from learnfly.px4 import LandedState, ParamError

PARAM_LIST_PERIOD = 0.5  # s: a flood of PARAM_REQUEST_LIST gets one answer per period

if TYPE_CHECKING:
    from fcu_sim.mavlink.endpoint import Endpoint, Out


# -- basic
def on_ping(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """PING request (target 0) -> PING with target = the sender."""
    if msg.target_system != 0:
        return []  # a reply to someone's ping, not a request
    return [(link, mav.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                            msg.get_srcComponent()))]


def on_timesync(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """TIMESYNC request (tc1 = 0) -> tc1 = sim time in ns."""
    if msg.tc1 != 0:
        return []
    return [(link, mav.MAVLink_timesync_message(int(t * 1e9), msg.ts1))]


# -- parameters
def _param_value(ep: Endpoint, name: str):
    store = ep.sim.params
    value, ptype = pcodec.encode_value(name, store[name])
    return mav.MAVLink_param_value_message(name.encode(), value, ptype, len(store.names),
                                           store.names.index(name))


def on_param_request_list(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """Every parameter in declaration order (one answer per 0.5 s)."""
    if not ep.for_us(msg):
        return []
    if t - ep.last_param_list.get(link, -math.inf) < PARAM_LIST_PERIOD:
        ep.counters["param_list_flood"] += 1
        return []
    ep.last_param_list[link] = t
    return [(link, _param_value(ep, n)) for n in ep.sim.params.names]


def on_param_request_read(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """One parameter by index (>= 0) or by name."""
    if not ep.for_us(msg):
        return []
    names = ep.sim.params.names
    if msg.param_index >= 0:
        if msg.param_index >= len(names):
            return []
        return [(link, _param_value(ep, names[msg.param_index]))]
    name = pcodec.param_id(msg.param_id)
    if name not in ep.sim.params:
        ep.sim.commander.say(f"Parameter {name!r} not found", 4)
        return []
    return [(link, _param_value(ep, name))]


def on_param_set(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """Range-checked store, echoed on every link (unchanged when refused)."""
    if not ep.for_us(msg):
        return []
    name = pcodec.param_id(msg.param_id)
    if name not in ep.sim.params:
        ep.sim.commander.say(f"Parameter {name!r} not found", 4)
        return []
    value = pcodec.decode_value(name, msg.param_value, msg.param_type)
    try:
        ep.sim.params.set(name, value)
        ep.counters["param_set"] += 1
        ep.events.append(f"parameter {name} = {value:g}")
    except ParamError as exc:
        ep.counters["param_refused"] += 1
        ep.sim.commander.say(str(exc).replace("PARAM_SET: ", "Param refused: "), 3)
    return [(None, _param_value(ep, name))]  # echo on every link, as PX4


def component_metadata(ep: Endpoint, t: float):
    """COMPONENT_METADATA: the URI and CRC of the "general" metadata file on MAVLink FTP."""
    general = ftp.files(ep)["/etc/extras/component_general.json"]
    return ComponentMetadataMessage(int(t * 1e3) & 0xFFFFFFFF, zlib.crc32(general),
                                    ftp.GENERAL_URI)


# -- the geodetic origin
def on_set_gps_global_origin(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """SET_GPS_GLOBAL_ORIGIN: a new origin of the local frame while on the ground (EKF2
    takes it only when not in air); GPS_GLOBAL_ORIGIN on every link. The local position
    does not move: the global position, home's and DO_REPOSITION targets shift."""
    if msg.target_system not in (0, ep.cfg.sysid):
        return []
    if ep.sim.commander.landed_state != LandedState.ON_GROUND:
        ep.refuse(t, "SET_GPS_GLOBAL_ORIGIN", "the origin can only change on the ground")
        return []
    ep.set_origin(GeodeticOrigin(msg.latitude * 1e-7, msg.longitude * 1e-7,
                                 msg.altitude * 1e-3))
    ep.events.append(f"new global origin {ep.origin}")
    return [(None, ep.telemetry.build(49, t, wall))]


def on_setup_signing(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """Ignored: keys never travel over the link."""
    # never accept, forward or log a key sent over the air: keys come from --signing-key
    ep.counters["setup_signing_ignored"] += 1
    return []


HANDLERS = {
    "PING": on_ping,
    "TIMESYNC": on_timesync,
    "PARAM_REQUEST_LIST": on_param_request_list,
    "PARAM_REQUEST_READ": on_param_request_read,
    "PARAM_SET": on_param_set,
    "SETUP_SIGNING": on_setup_signing,
    "SET_GPS_GLOBAL_ORIGIN": on_set_gps_global_origin,
}

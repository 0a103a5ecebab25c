"""The mission protocol and AUTO.MISSION on the in-process endpoint (sim time): upload,
retries and timeout, download, errors, then a 4-waypoint mission flown with each waypoint
reached inside its acceptance radius, RTL and landing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu_sim.harness import Simulation
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from learnfly.px4 import NavState
from tests.fcu_sim.mavlink.mav import stamped as _msg

NAN = math.nan
REL = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT



def _item(ep, seq, command, ned=(NAN, NAN), rel_alt=NAN, p1=0.0, p2=0.0, p4=NAN,
          frame=REL, mission_type=0):
    if math.isnan(ned[0]):
        x = y = 0
    else:
        lat, lon, _ = ep.origin.to_geodetic((ned[0], ned[1], 0.0))
        x, y = round(lat * 1e7), round(lon * 1e7)
    return _msg(mav.MAVLink_mission_item_int_message, 1, 1, seq, frame, command, 0, 1, p1, p2,
                0.0, p4, x, y, rel_alt, mission_type)


def _upload(ep, items, t=0.0, mission_type=0):
    out = ep.handle(_msg(mav.MAVLink_mission_count_message, 1, 1, len(items), mission_type),
                    "api", t, 0.0)
    for it in items:
        req = out[-1][1]
        assert req.get_type() == "MISSION_REQUEST_INT" and req.seq == it.seq, req
        out = ep.handle(it, "api", t, 0.0)
    return out[-1][1]


@pytest.fixture
def ep():
    sim = Simulation.create("antx", seed=4, setpoint_delay=0.0)
    return Endpoint(sim, EndpointConfig(), {"api": "onboard"})


def test_upload_download_clear_and_errors(ep):
    items = [_item(ep, 0, 16, (1.0, 0.0), 1.5, p2=0.3), _item(ep, 1, 178, p2=1.0, frame=2),
             _item(ep, 2, 20, frame=2)]
    ack = _upload(ep, items)
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", mav.MAV_MISSION_ACCEPTED)
    out = ep.handle(_msg(mav.MAVLink_mission_request_list_message, 1, 1, 0), "api", 0, 0)
    assert out[0][1].count == 3
    back = ep.handle(_msg(mav.MAVLink_mission_request_int_message, 1, 1, 0, 0), "api", 0, 0)
    assert (back[0][1].x, back[0][1].y, back[0][1].z) == (items[0].x, items[0].y, 1.5)
    f = ep.handle(_msg(mav.MAVLink_mission_request_message, 1, 1, 0, 0), "api", 0, 0)[0][1]
    assert f.get_type() == "MISSION_ITEM" and f.x == pytest.approx(items[0].x * 1e-7)
    # unsupported command, local frame, out-of-order item: the transfer ends with the reason
    assert _upload(ep, [_item(ep, 0, 31000, (1, 0), 1)]).type == mav.MAV_MISSION_UNSUPPORTED
    bad = _item(ep, 0, 16, (1, 0), 1, frame=mav.MAV_FRAME_LOCAL_NED)
    assert _upload(ep, [bad]).type == mav.MAV_MISSION_UNSUPPORTED_FRAME
    ep.handle(_msg(mav.MAVLink_mission_count_message, 1, 1, 2, 0), "api", 0.0, 0.0)
    out = ep.handle(_item(ep, 1, 16, (1, 0), 1), "api", 0.0, 0.0)
    assert out[0][1].type == mav.MAV_MISSION_INVALID_SEQUENCE
    assert len(ep.missions.plans[0]) == 3  # failed uploads keep the plan in use
    # fence and rally are stored per type
    fence = [_item(ep, k, 5001, (x, y), 0, p1=4, mission_type=1)
             for k, (x, y) in enumerate([(-5, -2), (5, -2), (5, 2), (-5, 2)])]
    assert _upload(ep, fence, mission_type=1).type == mav.MAV_MISSION_ACCEPTED
    assert len(ep.missions.plans[1]) == 4 and len(ep.missions.plans[0]) == 3
    out = ep.handle(_msg(mav.MAVLink_mission_clear_all_message, 1, 1, 255), "api", 0, 0)
    assert out[0][1].type == mav.MAV_MISSION_ACCEPTED
    assert ep.missions.plans == {0: [], 1: [], 2: []} and ep.sim.commander.mission is None


def test_requests_are_retried_every_250_ms_and_the_upload_times_out_after_5_s(ep):
    ep.handle(_msg(mav.MAVLink_mission_count_message, 1, 1, 2, 0), "api", 0.0, 0.0)
    times, texts = [], []
    for t in np.arange(0.004, 6.0, 0.004):
        for _, m in ep.periodic(float(t), 0.0):
            if m.get_type() == "MISSION_REQUEST_INT":
                times.append(float(t))
            elif m.get_type() == "STATUSTEXT":
                texts.append(m.text)
    assert len(times) == 19 and times[0] == pytest.approx(0.252, abs=0.005)  # 0.25 ... 4.75
    assert ep.missions.transfer is None
    assert any("operation timeout" in str(m) for m in texts)


def test_four_waypoint_mission_each_reached_within_its_radius_then_rtl_and_land(ep):
    sim = ep.sim
    wps = [(2.0, 1.0, 1.5), (2.0, -1.5, 2.0), (-2.0, -1.5, 1.5), (-2.0, 1.0, 1.0)]
    radius = 0.3
    items = [_item(ep, 0, 22, rel_alt=1.5)]
    items += [_item(ep, k + 1, 16, (n, e), h, p2=radius) for k, (n, e, h) in enumerate(wps)]
    items.insert(2, _item(ep, 2, 178, p2=1.0, frame=2))  # DO_CHANGE_SPEED 1 m/s
    for k, it in enumerate(items):
        it.seq = k
    items.append(_item(ep, len(items), 20, frame=2))  # RTL
    assert _upload(ep, items).type == mav.MAV_MISSION_ACCEPTED
    sim.run(1.0)
    assert sim.arm()
    out = ep.handle(_msg(mav.MAVLink_command_long_message, 1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0),
                    "api", sim.t, 0.0)
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
    assert sim.nav_state == NavState.AUTO_MISSION
    reached, at, peak_v, current = [], {}, 0.0, set()
    while sim.t < 90 and sim.armed:
        sim.run(0.02)
        for _, m in ep.periodic(sim.t, 0.0):
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.append(m.seq)
                at[m.seq] = sim.estimate.position.copy()
            elif m.get_type() == "MISSION_CURRENT":
                current.add(m.seq)
        if sim.nav_state == NavState.AUTO_MISSION and ep.sim.commander.mission.current >= 3:
            sp = sim.autopilot.active_setpoint  # the auto set-point moves at the cruise speed
            peak_v = max(peak_v, float(np.linalg.norm(sp.velocity[:2])))
    assert reached == list(range(len(items) - 1))  # RTL: handed over, not "reached" (PX4)
    wp_seqs = [k for k, it in enumerate(items) if it.command == 16]
    for seq, (n, e, h) in zip(wp_seqs, wps, strict=True):
        p = at[seq]
        assert math.hypot(p[0] - n, p[1] - e) <= radius, (seq, p)
        assert abs(-p[2] - h) <= sim.params["NAV_MC_ALT_RAD"]
    assert peak_v == pytest.approx(1.0, abs=1e-6)  # DO_CHANGE_SPEED 1 m/s
    assert not sim.armed and np.linalg.norm(sim.body.position[:2]) < 0.3  # home, landed
    assert current >= {0, 1, 3, 4}

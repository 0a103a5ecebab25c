"""A geofence that holds (issue 16): whatever a client sends, the true position stays
within 0.3 m of the arena box (12 x 6 x 4 m: north edge at 6 m, east edge at 3 m).
DO_REPOSITION outside (10 m out, lat = 1e30) is refused as PX4's navigator refuses it;
offboard set-points beyond the fence are stopped by the predictive check (``GF_PREDICT``):
the vehicle brakes to a hold inside before the boundary; a vehicle armed outside (forced)
is brought back inside."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.geofence import Geofence
from fcu_sim.harness import Simulation
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from learnfly.px4 import NavState
from tests.fcu_sim.mavlink.mav import stamped as _msg

NAN = math.nan
GOAL = 0.3  # m: worst true excursion past the fence
FENCE = Geofence.arena()



def excursion(p) -> float:
    """How far ``p`` (NED) is outside the fence, m (0 inside)."""
    lo, hi = np.asarray(FENCE.lo), np.asarray(FENCE.hi)
    return float(np.max(np.maximum(np.maximum(lo - p, p - hi), 0.0)))


@pytest.fixture
def flying():
    sim = Simulation.create("antx", seed=8, setpoint_delay=0.0)
    sim.commander.geofence = FENCE
    sim.params.set("GF_ACTION", 2)  # as fcu-sim sets it: hold, then land
    ep = Endpoint(sim, EndpointConfig(), {"api": "onboard"})
    sim.run(1.0)
    assert sim.arm() and sim.takeoff()
    sim.run(8.0)
    return sim, ep


def fly(sim, seconds: float, each=None) -> float:
    """Run ``seconds`` of sim time; the worst true excursion past the fence."""
    worst = 0.0
    for _ in range(round(seconds / 0.01)):
        if each is not None:
            each()
        sim.run(0.01)
        worst = max(worst, excursion(sim.body.position))
    return worst


def _reposition(ep, sim, lat, lon):
    m = _msg(mav.MAVLink_command_int_message, 1, 1, 0, 192, 0, 0, -1, 1, 0, NAN,
             lat, lon, NAN)
    return ep.handle(m, "api", sim.t, 0.0)[0][1].result


def test_reposition_outside_is_refused_and_the_vehicle_stays(flying):
    sim, ep = flying
    lat, lon, _ = ep.origin.to_geodetic((10.0, 0.0, 0.0))
    assert _reposition(ep, sim, round(lat * 1e7), round(lon * 1e7)) == mav.MAV_RESULT_DENIED
    assert fly(sim, 5.0) == 0.0 and np.linalg.norm(sim.body.position[:2]) < 0.1
    m = _msg(mav.MAVLink_command_long_message, 1, 1, 192, 0, -1, 1, 0, NAN, 1e30, 0.0, NAN)
    assert ep.handle(m, "api", sim.t, 0.0)[0][1].result == mav.MAV_RESULT_DENIED
    assert fly(sim, 5.0) == 0.0
    texts = [str(m.text) for _, m in ep.periodic(sim.t, 0.0) if m.get_type() == "STATUSTEXT"]
    assert sum("Reposition is outside geofence" in t for t in texts) == 2
    lat, lon, _ = ep.origin.to_geodetic((4.0, 0.0, 0.0))  # inside: flown
    assert _reposition(ep, sim, round(lat * 1e7), round(lon * 1e7)) == mav.MAV_RESULT_ACCEPTED
    fly(sim, 6.0)
    assert sim.body.position[0] == pytest.approx(4.0, abs=0.1)


def _offboard(sim, sp):
    def each():
        sim.commander.offboard_setpoint(sim.t, sp)
    each()
    sim.run(0.2)
    each()
    assert sim.commander.set_mode(NavState.OFFBOARD, sim.t)[0]
    return each


def test_offboard_position_target_7_5_m_out_brakes_before_the_fence(flying):
    sim, _ = flying
    each = _offboard(sim, TrajectorySetpoint.hold(np.array([7.5, 0.0, -2.0]), 0.0))
    worst = fly(sim, 15.0, each)
    print(f"offboard target 7.5 m N: worst excursion {worst:.3f} m")
    assert worst <= GOAL
    texts = [t for _, t in sim.commander.messages]
    assert "Failsafe: geofence, holding then landing" in texts
    assert not sim.armed and FENCE.contains(sim.body.position)  # held, landed inside


@pytest.mark.parametrize("axis, start", [(0, 4.5), (1, 1.5)])
def test_offboard_velocity_1_m_s_across_stops_at_the_fence(flying, axis, start):
    sim, ep = flying
    tgt = np.zeros(3)
    tgt[axis] = start
    lat, lon, _ = ep.origin.to_geodetic(tgt)
    assert _reposition(ep, sim, round(lat * 1e7), round(lon * 1e7)) == mav.MAV_RESULT_ACCEPTED
    fly(sim, 8.0)
    sp = TrajectorySetpoint.empty()
    sp.velocity = np.zeros(3)
    sp.velocity[axis] = 1.0
    sp.yaw = 0.0
    worst = fly(sim, 10.0, _offboard(sim, sp))
    print(f"1 m/s across axis {axis}: worst excursion {worst:.3f} m")
    assert worst <= GOAL


def test_forced_arm_outside_is_brought_back_inside():
    sim = Simulation.create("antx", seed=9, setpoint_delay=0.0)
    sim.commander.geofence = Geofence((1.0, -3.0, -4.0), (7.0, 3.0, math.inf))  # 0,0 outside
    sim.params.set("GF_ACTION", 2)
    sim.run(1.0)
    assert not sim.arm() and sim.arm(force=True) and sim.takeoff()
    sim.run(10.0)
    assert sim.commander.geofence.contains(sim.body.position)  # held inside, as PX4 acts


def test_a_mission_with_a_waypoint_outside_is_rejected_and_cannot_start(flying):
    from tests.fcu_sim.mavlink.test_mission import _item, _upload

    sim, ep = flying
    items = [_item(ep, 0, 16, (2.0, 0.0), 2.0, p2=0.3), _item(ep, 1, 16, (8.0, 0.0), 2.0)]
    assert _upload(ep, items, t=sim.t).type == mav.MAV_MISSION_ACCEPTED  # stored, as PX4
    assert sim.commander.mission is None
    assert not sim.commander.set_mode(NavState.AUTO_MISSION, sim.t)[0]
    chunks = [m.text for _, m in ep.periodic(sim.t, 0.0) if m.get_type() == "STATUSTEXT"]
    text = "".join(c.decode() if isinstance(c, bytes) else c for c in chunks)  # 50-char chunks
    assert "Mission rejected: geofence violation for waypoint 1" in text
    assert fly(sim, 3.0) == 0.0

"""The in-process arena refuses exactly what fcu-sim's MAVLink endpoint refuses.

Each FCC action is encoded by hand as the MAVLink message MAVSDK sends for it
(:mod:`fcc.mavlink_encoding`), packed and parsed by pymavlink, and handed to a real
:class:`fcu_sim.mavlink.endpoint.Endpoint`; the same action also goes the in-process
arena's (and lockstep FCC's) way, :class:`fcc.mavlink_fcu.MavlinkFcu` through
:class:`gcs.inprocess.MavlinkWire`. Both must refuse the same actions for the same reason
(and accept the rest); in a flight, a refused set-point is counted and not flown: the
vehicle holds.
"""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcc import actions as act
from fcc import mavlink_encoding as enc
from fcc.mavlink_fcu import MavlinkFcu
from fcu_sim.harness import Simulation
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from gcs.inprocess import InProcessArena, MavlinkWire
from learnfly import commands as cmds
from learnfly.px4 import NavState

NAN = math.nan
HOVER = (0.0, 0.0, -2.0)
LEVEL = (1.0, 0.0, 0.0, 0.0)
BAD = {
    "NaN yaw (set_position_ned does not ignore yaw)": act.PositionSetpoint(HOVER, yaw=NAN),
    "yaw 20 rad": act.PositionSetpoint(HOVER, yaw=20.0),
    "position 1e5 m": act.PositionSetpoint((1e5, 0.0, -2.0), yaw=0.0),
    "NaN north": act.PositionSetpoint((NAN, 0.0, -2.0), yaw=0.0),
    "infinite down": act.PositionSetpoint((0.0, 0.0, -math.inf), yaw=0.0),
    "velocity partly NaN": act.PositionSetpoint(HOVER, (1.0, NAN, 0.0), yaw=0.0),
    "acceleration 500 m/s2": act.PositionSetpoint(HOVER, (0.0, 0.0, 0.0), (500.0, 0.0, 0.0),
                                                  yaw=0.0),
    "velocity 1e3 m/s": act.PositionSetpoint(HOVER, (1e3, 0.0, 0.0), yaw=0.0),
    "non-unit quaternion": act.AttitudeSetpoint((2.0, 0.0, 0.0, 0.0), 0.5),
    "NaN quaternion": act.AttitudeSetpoint((NAN, 0.0, 0.0, 0.0), 0.5),
    "thrust 1.5": act.AttitudeSetpoint(LEVEL, 1.5),
    "thrust -0.1": act.AttitudeSetpoint(LEVEL, -0.1),
    "NaN thrust": act.AttitudeSetpoint(LEVEL, NAN),
    "vision 1e5 m": act.VisionPose(1.0, (1e5, 0.0, 0.0), LEVEL),
    "vision NaN": act.VisionPose(1.0, (0.0, NAN, 0.0), LEVEL),
}
GOOD = {
    "hover": act.PositionSetpoint(HOVER, yaw=0.0),
    "with velocity": act.PositionSetpoint(HOVER, (0.5, 0.0, 0.0), yaw=0.3),
    "with feed-forwards (L1)": act.PositionSetpoint(HOVER, (0.0, 0.0, 0.0), (0.2, -0.1, 0.0),
                                                    yaw=-3.0),
    "attitude": act.AttitudeSetpoint((0.9950, 0.0998, 0.0, 0.0), 0.45),
    "quaternion 0.5 % long": act.AttitudeSetpoint((1.005, 0.0, 0.0, 0.0), 0.45),
    "vision": act.VisionPose(1.0, (0.1, -0.2, -0.05), (0.7071, 0.0, 0.0, 0.7071)),
}
_MAV = mav.MAVLink(None, srcSystem=1, srcComponent=191)


def _wire(action) -> object:
    """The MAVLink message MAVSDK puts on the wire for ``action``, packed and parsed."""
    m = enc.encode(action)
    match m:
        case enc.SetPositionTargetLocalNed():
            msg = mav.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, m.coordinate_frame, m.type_mask, m.x, m.y, m.z, m.vx, m.vy, m.vz,
                m.afx, m.afy, m.afz, m.yaw, m.yaw_rate)
        case enc.SetAttitudeTarget():
            msg = mav.MAVLink_set_attitude_target_message(
                0, 1, 1, m.type_mask, m.q, m.body_roll_rate, m.body_pitch_rate,
                m.body_yaw_rate, m.thrust)  # thrust_body: not in pymavlink's common.xml
        case enc.VisionPositionEstimate():
            msg = mav.MAVLink_vision_position_estimate_message(
                m.usec, m.x, m.y, m.z, m.roll, m.pitch, m.yaw, m.covariance, m.reset_counter)
    return _MAV.decode(bytearray(msg.pack(_MAV)))


def _verdict(messages) -> tuple[bool, str]:
    sim = Simulation.create("antx", seed=0)
    ep = Endpoint(sim, EndpointConfig(vision="mavlink"), {"api": "onboard"})
    for m in messages:
        ep.handle(m, "api", 0.0, 0.0)
    refused = sum(n for k, n in ep.counters.items() if k.endswith("_refused"))
    texts = [text for _, text in sim.commander.messages if "refused" in text]
    return refused == 0, texts[-1].split("so far): ", 1)[1] if texts else ""


def _endpoint_verdict(action) -> tuple[bool, str]:
    return _verdict([_wire(action)])


def _inprocess_verdict(action) -> tuple[bool, str]:
    fcu = MavlinkFcu()
    fcu.execute(action, 0.0)
    return _verdict(MavlinkWire(1, 191).through(fcu.take()))


@pytest.mark.parametrize("name", list(BAD))
def test_bad_actions_are_refused_alike(name):
    action = BAD[name]
    ok_ep, why_ep = _endpoint_verdict(action)
    ok_ip, why_ip = _inprocess_verdict(action)
    print(f"{name}: {why_ip}")
    assert not ok_ep and not ok_ip
    assert why_ip == why_ep and why_ip


@pytest.mark.parametrize("name", list(GOOD))
def test_good_actions_are_accepted_alike(name):
    assert _endpoint_verdict(GOOD[name]) == (True, "")
    assert _inprocess_verdict(GOOD[name]) == (True, "")


def test_a_refused_setpoint_in_flight_is_counted_and_the_vehicle_holds():
    a = InProcessArena("antx", seed=6)
    a.run(1.0)
    a.command(cmds.Arm())
    a.command(cmds.Takeoff(altitude=2.0))
    a.run(0.1)
    assert a.run_until(lambda s: s.sim.nav_state == NavState.AUTO_LOITER, 20.0)
    a.command(cmds.Goto(position=list(HOVER), yaw=0.0))
    a.run(4.0)
    step = a.fcc.step
    injected = []

    def step_with_a_bad_setpoint(t):  # the FCC emits one garbage set-point mid-hover
        out = step(t)
        if not injected and any(isinstance(x, act.PositionSetpoint) for x in out):
            injected.append(t)
            out.append(act.PositionSetpoint((1e5, 0.0, -2.0), yaw=0.0))
        return out

    a.fcc.step = step_with_a_bad_setpoint
    worst = 0.0
    for _ in range(300):  # 3 s
        a.run(0.01)
        worst = max(worst, float(np.linalg.norm(a.truth.position - HOVER)))
        assert abs(a.sim.commander.offboard_sp.position[0]) < 1.0  # never flown
    print(f"refused in flight: {a.refusals()}; worst deviation {100 * worst:.1f} cm")
    assert injected and a.refusals() == {"Set-point_refused": 1}
    assert a.sim.nav_state == NavState.OFFBOARD and worst < 0.05

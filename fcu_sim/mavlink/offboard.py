"""The endpoint's offboard inputs (PX4 ``mavlink_receiver.cpp``): position and attitude
set-points, checked by :mod:`fcu_sim.mavlink.setpoints` and handed to the commander (a
valid one is a keep-alive in every mode; an invalid one is refused, counted and never
applied), and external vision (VISION_POSITION_ESTIMATE, ODOMETRY) fused by the estimator.
Handlers of :class:`fcu_sim.mavlink.endpoint.Endpoint`: ``handler(ep, msg, link, t, wall)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.manual_control import Sticks
from fcu_sim.mavlink import setpoints

if TYPE_CHECKING:
    from fcu_sim.mavlink.endpoint import Endpoint, Out


# -- offboard set-points (a valid one is a keep-alive in every mode)
def _offboard(ep: Endpoint, sp, reason: str, t: float) -> None:
    if isinstance(sp, TrajectorySetpoint) and ep.sim.setpoint_delay > 0:
        # the arena's transport chain (Wi-Fi, ROS, serial) modelled by --setpoint-delay:
        # the set-point reaches the commander that much later (checked on delivery)
        ep.sim.send(sp)
        ep.counters["setpoints_accepted"] += 1
        return
    if sp is None or not ep.sim.commander.offboard_setpoint(t, sp):
        ep.refuse(t, "Set-point", reason or "invalid set-point")
        return
    ep.counters["setpoints_accepted"] += 1


def on_set_position_target_local_ned(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """LOCAL_NED / BODY_NED position, velocity, acceleration set-point."""
    if not ep.for_us(msg):
        return []
    sp, reason = setpoints.position_target(
        msg.coordinate_frame, msg.type_mask, (msg.x, msg.y, msg.z),
        (msg.vx, msg.vy, msg.vz), (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate,
        ep.sim.estimate.yaw)
    _offboard(ep, sp, reason, t)
    return []


def on_set_position_target_global_int(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """GLOBAL_INT / GLOBAL_RELATIVE_ALT_INT set-point, converted to NED."""
    if not ep.for_us(msg):
        return []
    frame = msg.coordinate_frame
    sp, reason = None, f"global frame {frame} not supported (use 5 or 6)"
    if frame in (mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        alt = msg.alt
        if frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
            alt += ep.origin.alt_m - ep.sim.commander.home[2]
        ned = ep.origin.to_ned(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
        sp, reason = setpoints.position_target(
            setpoints.FRAME_LOCAL_NED, msg.type_mask, ned, (msg.vx, msg.vy, msg.vz),
            (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate, ep.sim.estimate.yaw)
    _offboard(ep, sp, reason, t)
    return []


def on_set_attitude_target(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """Attitude or body-rate set-point with collective thrust."""
    if not ep.for_us(msg):
        return []
    sp, reason = setpoints.attitude_target(
        msg.type_mask, msg.q, (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate),
        msg.thrust, getattr(msg, "thrust_body", None))
    _offboard(ep, sp, reason, t)
    return []


# -- sticks
def on_manual_control(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """MANUAL_CONTROL (QGC's virtual joystick, MAVSDK ManualControl): the sticks of
    POSCTL / ALTCTL, mapped as PX4 (:mod:`fcu_sim.manual_control`)."""
    if msg.target not in (0, ep.cfg.sysid):
        return []
    sticks = Sticks.from_mavlink(msg.x, msg.y, msg.z, msg.r, t)
    if ep.sim.commander.manual_input(t, sticks):
        ep.counters["manual_control"] += 1
    else:
        ep.refuse(t, "Manual control", "COM_RC_IN_MODE does not take MAVLink input")
    return []


# -- external vision
def _vision(ep: Endpoint, sample, reason: str, t: float) -> None:
    if sample is None:
        ep.refuse(t, "Vision", reason)
        return
    if not ep.vision_external:
        ep.vision_external = True
        ep.sim.vision_enabled = False
        ep.events.append("external vision received: in-process vision off")
    if ep.sim.autopilot.on_position_fix(sample, "vision"):
        ep.counters["vision_fused"] += 1
    else:
        ep.counters["vision_not_fused"] += 1


def on_vision_position_estimate(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """External vision fix (usec = capture time, sim time)."""
    if ep.cfg.vision == "internal":
        return []
    sample, reason = setpoints.vision_fix(t, (msg.x, msg.y, msg.z),
                                          euler=(msg.roll, msg.pitch, msg.yaw))
    latency = t - msg.usec * 1e-6  # usec carries the capture time (sim time)
    if 0.0 <= latency < 5.0:
        ep.vision_latency.append(latency)
    _vision(ep, sample, reason, t)
    return []


def on_odometry(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """ODOMETRY of a VISION or VIO estimator in LOCAL_NED / LOCAL_FRD."""
    if ep.cfg.vision == "internal":
        return []
    if msg.estimator_type not in (setpoints.ESTIMATOR_VISION, setpoints.ESTIMATOR_VIO):
        ep.refuse(t, "Odometry", f"estimator_type {msg.estimator_type} is not "
                  "VISION (2) or VIO (3)")
        return []
    if msg.frame_id not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_FRD):
        ep.refuse(t, "Odometry", f"frame_id {msg.frame_id} not supported (1 or 20)")
        return []
    sample, reason = setpoints.vision_fix(t, (msg.x, msg.y, msg.z), q=msg.q)
    _vision(ep, sample, reason, t)
    return []


HANDLERS = {
    "SET_POSITION_TARGET_LOCAL_NED": on_set_position_target_local_ned,
    "SET_POSITION_TARGET_GLOBAL_INT": on_set_position_target_global_int,
    "SET_ATTITUDE_TARGET": on_set_attitude_target,
    "VISION_POSITION_ESTIMATE": on_vision_position_estimate,
    "ODOMETRY": on_odometry,
    "MANUAL_CONTROL": on_manual_control,
}

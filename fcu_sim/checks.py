"""The commander's refusal rules, as PX4's ``HealthAndArmingChecks``: why arming or
entering OFFBOARD would be refused now, and whether an offboard set-point is acceptable.
Pure functions of the state they are given; the reasons are the STATUSTEXT the pilot reads.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fcu_sim.control.position import TrajectorySetpoint
from learnfly.px4 import NavState

if TYPE_CHECKING:
    from fcu_sim.commander import AttitudeSetpoint, Estimate

OFFBOARD_ALIVE_S = 0.5  # s: the stream must have a set-point this recent to enter OFFBOARD
# user modes that need a valid local position to arm in
ARM_POSITION_MODES = (NavState.POSCTL, NavState.AUTO_LOITER, NavState.AUTO_TAKEOFF,
                      NavState.OFFBOARD, NavState.AUTO_MISSION)


def offboard_refusal(t: float, sp: TrajectorySetpoint | AttitudeSetpoint | None,
                     sp_time: float, est: Estimate | None) -> str:
    """Why OFFBOARD cannot be entered at sim time ``t`` ("" if it can).

    Parameters
    ----------
    t : float
        Sim time, s.
    sp, sp_time : set-point or None, float
        The last valid offboard set-point and its sim time.
    est : Estimate or None
        The latest estimate (None before the first tick).
    """
    if t - sp_time > OFFBOARD_ALIVE_S or sp is None:
        return "no offboard set-point stream"
    if isinstance(sp, TrajectorySetpoint):
        if est is None or not (est.position_valid or np.all(np.isnan(sp.position))):
            return "no local position for position set-points"
    return ""


def prearm_failure(t: float, user_mode: NavState, est: Estimate | None,
                   offboard_sp: TrajectorySetpoint | AttitudeSetpoint | None,
                   offboard_sp_time: float, geofence_breached: bool) -> str:
    """Why arming in ``user_mode`` would be refused at sim time ``t`` ("" if it would not)."""
    if est is None or not est.attitude_valid:
        return "attitude estimate not valid"
    if user_mode in ARM_POSITION_MODES and not est.position_valid:
        return "no valid local position (check external vision or GPS)"
    if user_mode == NavState.OFFBOARD:
        reason = offboard_refusal(t, offboard_sp, offboard_sp_time, est)
        if reason:
            return reason
    if geofence_breached:
        return "vehicle outside the geofence"
    return ""


def mode_refusal(mode: NavState, mission, orbit, manual_ok: bool) -> str:
    """Why ``mode`` cannot be entered for lack of what it needs ("" if it can), as PX4's
    mode requirements: MANUAL / STABILIZED / ACRO need RC (none is modelled), POSCTL and
    ALTCTL manual control input (MANUAL_CONTROL), AUTO.MISSION a mission, ORBIT a
    DO_ORBIT."""
    if mode in (NavState.MANUAL, NavState.ACRO, NavState.STABILIZED):
        return f"{mode.name} not available without RC"
    if mode in (NavState.POSCTL, NavState.ALTCTL) and not manual_ok:
        return "no manual control input"
    if mode == NavState.AUTO_MISSION and not (mission and mission.steps):
        return "no mission"
    if mode == NavState.ORBIT and orbit is None:
        return "no orbit (send DO_ORBIT)"
    return ""


def setpoint_acceptable(sp: TrajectorySetpoint | AttitudeSetpoint) -> bool:
    """Whether the commander may store offboard set-point ``sp``: a trajectory set-point
    with every axis set and no infinity (NaN is "not set"); an attitude set-point with a
    unit quaternion or roll and pitch rates, and a finite thrust in 0..1."""
    if isinstance(sp, TrajectorySetpoint):
        if math.isinf(sp.yaw):
            return False
        for p, v, a in zip(np.asarray(sp.position, dtype=float).tolist(),
                           np.asarray(sp.velocity, dtype=float).tolist(),
                           np.asarray(sp.acceleration, dtype=float).tolist(), strict=True):
            if math.isinf(p) or math.isinf(v) or math.isinf(a) or \
                    not (math.isfinite(p) or math.isfinite(v) or math.isfinite(a)):
                return False  # an infinity, or an axis with nothing set
        return True
    q_ok = np.all(np.isfinite(sp.q_d)) and abs(np.linalg.norm(sp.q_d) - 1) < 1e-2
    rates_ok = np.all(np.isfinite(sp.body_rates[:2]))
    return bool((q_ok or rates_ok) and math.isfinite(sp.thrust) and 0 <= sp.thrust <= 1)

"""The commander's flight tasks: what each mode flies (PX4's ``FlightTask`` and
navigator, in one place). :class:`FlightTasks` is mixed into
:class:`fcu_sim.commander.Commander`: :meth:`_enter` sets a mode's target when it is
entered, :meth:`_setpoint` is the set-point it tracks each tick. AUTO.RTL flies to the
closest safe point (home or an uploaded rally point, PX4's ``RTL_TYPE`` 0) and lands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fcu_sim.control.auto_trajectory import auto_step
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.manual_control import Sticks
from fcu_sim.orbit import ON_CIRCLE
from fcu_sim.physics.rotation import euler_to_quat
from learnfly.px4 import LandedState, NavState

if TYPE_CHECKING:
    from fcu_sim.commander import Estimate

RTL_MIN_CLIMB = 1.0  # m above home: the lowest return altitude (the arena is 4 m high)
RTL_ARRIVED = 0.2  # m horizontal: the return point is reached, land


@dataclass
class AttitudeSetpoint:
    """Offboard attitude + normalised collective thrust; NaN body rates are "not set"."""

    q_d: np.ndarray
    thrust: float
    body_rates: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    yawspeed_ff: float = math.nan


class FlightTasks:
    """Mode entry and set-points; needs the commander's state (``params``, ``_est``,
    ``_target``, ``_target_yaw``, ``_auto_sp_pos``, ``home``, ``geofence``,
    ``rally_points``, ``mission``, ``cruise``, ``outer_hz``)."""

    def rtl_destination(self, pos: np.ndarray) -> np.ndarray:
        """The closest safe point horizontally: home or a rally point (NED; the return
        flies at the current height, at least ``RTL_MIN_CLIMB`` above home, then lands)."""
        points = [self.home] + [np.asarray(r, dtype=float) for r in self.rally_points]
        return min(points, key=lambda p: float(np.linalg.norm(p[:2] - pos[:2])))

    def _enter(self, mode: NavState, t: float) -> None:
        """Set the target of ``mode`` as it is entered at ``t``."""
        self.nav_state = mode
        est = self._est
        pos = self._position().copy()
        yaw = est.yaw if est is not None else 0.0
        if mode in (NavState.AUTO_LOITER, NavState.POSCTL, NavState.ALTCTL, NavState.ORBIT):
            vel = est.velocity if est is not None else np.zeros(3)
            brake = vel * np.linalg.norm(vel) / (2.0 * self.params["MPC_ACC_HOR"])
            self._target = pos + brake if self.geofence is None else \
                self.geofence.clip(pos + brake)  # never hold outside the fence
            self._target_yaw = yaw
            self._auto_sp_pos = pos.copy()
            self.manual_task.reset(yaw)
            if mode == NavState.ORBIT:  # first to the nearest point of the circle
                self._target = self.orbit_task.approach_point(pos)
                self.orbit_task.on_circle = False
        elif mode == NavState.AUTO_TAKEOFF:
            if self._target is None or self._target[2] >= pos[2]:
                self._target = pos.copy()
                self._target[2] = self.home[2] - self.params["MIS_TAKEOFF_ALT"]
            self._target_yaw = yaw
            self._auto_sp_pos = pos.copy()
        elif mode == NavState.AUTO_LAND:
            self._target = pos
            self._target_yaw = yaw
        elif mode == NavState.AUTO_RTL:
            dest = self.rtl_destination(pos)
            self._target = np.array([dest[0], dest[1], min(pos[2], self.home[2] - RTL_MIN_CLIMB)])
            self._target_yaw = yaw
            self._auto_sp_pos = pos.copy()
        elif mode == NavState.DESCEND:
            self._target_yaw = yaw
        elif mode == NavState.AUTO_MISSION:
            self.mission.start(pos, self.landed_state == LandedState.ON_GROUND,
                               float(self.home[2]), self.params["MIS_TAKEOFF_ALT"])
            self._target, self._target_yaw, self._auto_sp_pos = pos, yaw, pos.copy()
        if mode == NavState.AUTO_LAND and self.landed_state == LandedState.IN_AIR:
            self.landed_state = LandedState.LANDING

    def _setpoint(self, t: float, est: Estimate) -> TrajectorySetpoint | AttitudeSetpoint:
        mode = self.nav_state
        if mode == NavState.OFFBOARD and self.offboard_sp is not None:
            return self.offboard_sp
        if mode == NavState.AUTO_LAND:
            sp = TrajectorySetpoint.empty()
            sp.position[:2] = self._target[:2]
            sp.velocity[2] = self.params["MPC_LAND_SPEED"]
            sp.yaw = self._target_yaw
            return sp
        if mode == NavState.AUTO_MISSION:
            return self._mission_sp(t, est)
        if mode in (NavState.POSCTL, NavState.ALTCTL):
            sticks = self.manual if self.manual_ok(t) else Sticks(0.0, 0.0, 0.0, 0.0, t)
            return self.manual_task.setpoint(sticks, est.position, est.velocity, self.params,
                                             1.0 / self.outer_hz, mode == NavState.ALTCTL)
        if mode == NavState.ORBIT:
            return self._orbit_sp(t, est)
        if mode == NavState.DESCEND:
            return AttitudeSetpoint(euler_to_quat(0.0, 0.0, self._target_yaw),
                                    0.9 * self.params["MPC_THR_HOVER"])
        if mode in (NavState.AUTO_TAKEOFF, NavState.AUTO_LOITER, NavState.AUTO_RTL):
            sp = self._auto_track(t)
            if mode == NavState.AUTO_TAKEOFF and abs(est.position[2] - self._target[2]) < 0.05:
                self.nav_state = self.user_mode = NavState.AUTO_LOITER
                self.say("Takeoff complete, holding", 6)
            if mode == NavState.AUTO_RTL and np.linalg.norm(est.position[:2]
                                                            - self._target[:2]) < RTL_ARRIVED:
                self._enter(NavState.AUTO_LAND, t)
            return sp
        return TrajectorySetpoint.hold(self._target, self._target_yaw)

    def _mission_sp(self, t: float, est: Estimate) -> TrajectorySetpoint:
        """AUTO.MISSION: fly the executor's directive (:mod:`fcu_sim.mission`)."""
        d = self.mission.target(t, est.position, self.params, float(self.home[2]))
        self.cruise = d.cruise
        if d.kind in ("land", "rtl", "hold"):
            mode = {"land": NavState.AUTO_LAND, "rtl": NavState.AUTO_RTL,
                    "hold": NavState.AUTO_LOITER}[d.kind]
            if d.kind == "land":
                self.mission.advance()  # MISSION_ITEM_REACHED when the descent starts
            self.user_mode = mode
            self._enter(mode, t)
            if d.kind == "hold":
                self.say("Mission finished, holding", 6)
            return self._setpoint(t, est)
        self._target = d.target
        self._target_yaw = d.yaw if math.isfinite(d.yaw) else self._target_yaw
        return self._auto_track(t)

    def _orbit_sp(self, t: float, est: Estimate) -> TrajectorySetpoint:
        """ORBIT: the auto set-point to the circle, then along it (:mod:`fcu_sim.orbit`)."""
        o = self.orbit_task
        if not o.on_circle:
            sp = self._auto_track(t)
            o.on_circle = bool(np.linalg.norm(est.position - self._target) < ON_CIRCLE)
            return sp
        return o.setpoint(est.position, 1.0 / self.outer_hz)

    def _auto_track(self, t: float) -> TrajectorySetpoint:
        """The auto modes' moving set-point (:func:`fcu_sim.control.auto_trajectory.auto_step`)."""
        if self._auto_sp_pos is None:
            self._auto_sp_pos = self._target.copy()
        sp = auto_step(self._auto_sp_pos, self._target, self._target_yaw, self.params,
                       1.0 / self.outer_hz, self.cruise)
        self._auto_sp_pos = sp.position.copy()
        return sp

    def _wants_takeoff(self, est: Estimate, sp, t: float) -> bool:
        if self.nav_state == NavState.AUTO_TAKEOFF:
            return True
        if isinstance(sp, AttitudeSetpoint):
            return sp.thrust > 0.5 * self.params["MPC_THR_HOVER"] and \
                self.nav_state == NavState.OFFBOARD
        if self.nav_state == NavState.OFFBOARD and isinstance(sp, TrajectorySetpoint):
            z, vz, az = float(sp.position[2]), float(sp.velocity[2]), float(sp.acceleration[2])
            return bool(math.isfinite(z) and z < est.position[2] - 0.2) or \
                (math.isfinite(vz) and vz < -0.1) or (math.isfinite(az) and az < -0.1)
        if self.nav_state in (NavState.POSCTL, NavState.ALTCTL):  # throttle stick up
            return bool(self.manual_ok(t) and self.manual.throttle
                        > self.params["MPC_HOLD_DZ"])
        if self.nav_state in (NavState.AUTO_LOITER, NavState.AUTO_MISSION) \
                and self._target is not None:
            return bool(self._target[2] < est.position[2] - 0.2)
        return False


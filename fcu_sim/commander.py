"""Commander core: flight modes, arming, take-off, landing, hold, offboard and failsafes.

A clock-free state machine in PX4's terms (``docs/fcu_sim.md``). Each position-loop
tick the autopilot calls :meth:`Commander.update` with the estimate; the commander answers
with what the controllers should track: a :class:`TrajectorySetpoint`, an
:class:`AttitudeSetpoint`, or nothing (motors idle / off). Every refusal and failsafe is
queued as a status text for the MAVLink shell to send.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.geofence import Geofence
from fcu_sim.physics.rotation import euler_to_quat
from learnfly.px4 import LandedState, NavState, ParamStore


@dataclass
class AttitudeSetpoint:
    """Offboard attitude + normalised collective thrust; NaN body rates are "not set"."""

    q_d: np.ndarray
    thrust: float
    body_rates: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    yawspeed_ff: float = math.nan


@dataclass
class Estimate:
    """What the commander sees of the estimator each tick."""

    position: np.ndarray
    velocity: np.ndarray
    yaw: float
    position_valid: bool
    velocity_valid: bool
    attitude_valid: bool


class Commander:
    """PX4-like commander. ``t`` is sim time in seconds, passed into every call."""

    OFFBOARD_ALIVE_S = 0.5  # the stream must have a set-point this recent to enter OFFBOARD
    Z_BRAKE_ACC = 0.7  # m/s²: vertical braking of the auto set-point (smooth take-off)

    def __init__(self, params: ParamStore, outer_hz: float = 100.0,
                 home: np.ndarray | None = None, geofence: Geofence | None = None):
        self.params = params
        self.geofence = geofence  # None: no fence (the in-process default)
        self.outer_hz = outer_hz  # the rate at which the autopilot calls update()
        self.armed = False
        self.user_mode = NavState.AUTO_LOITER
        self.nav_state = NavState.AUTO_LOITER
        self.landed_state = LandedState.ON_GROUND
        self.home = np.zeros(3) if home is None else np.array(home, dtype=float)
        self.failsafe = False
        self.messages: deque[tuple[int, str]] = deque(maxlen=64)  # (MAV_SEVERITY, text)
        self.offboard_sp: TrajectorySetpoint | AttitudeSetpoint | None = None
        self.offboard_sp_time = -math.inf
        self._hold_sp: TrajectorySetpoint | None = None
        self._target: np.ndarray | None = None
        self._target_yaw = math.nan
        self._auto_sp_pos: np.ndarray | None = None
        self._t = 0.0
        self._armed_time = -math.inf
        self._landed_since = -math.inf
        self._low_thrust_since = -math.inf
        self._vz_window = (-math.inf, 0.0)
        self._vz_was_steady = False
        self._failsafe_hold_until = math.inf
        self._took_off = False
        self._last_thrust = 0.0
        self._est: Estimate | None = None
        self.geofence_breached = False

    # ---- messages -------------------------------------------------------------------
    def say(self, text: str, severity: int = 4) -> None:
        """Queue a STATUSTEXT (MAV_SEVERITY: 2 critical, 3 error, 4 warning, 6 info)."""
        self.messages.append((severity, text))

    # ---- commands -------------------------------------------------------------------
    def arm(self, t: float, force: bool = False) -> tuple[bool, str]:
        if self.armed:
            return True, "already armed"
        if not force:
            reason = self._prearm_failure(t)
            if reason:
                self.say(f"Arming denied: {reason}", 3)
                return False, reason
        self.armed = True
        self._armed_time = t
        self._took_off = False
        self.landed_state = LandedState.ON_GROUND
        self.failsafe = False
        est = self._est
        if est is not None and est.position_valid:
            self.home = est.position.copy()
            self.home[2] = min(self.home[2], 0.0) if self.home[2] > -0.3 else self.home[2]
        self._enter(self.user_mode, t)
        self.say("Armed", 6)
        return True, "armed"

    def disarm(self, t: float, force: bool = False, reason: str = "") -> tuple[bool, str]:
        if not self.armed:
            return True, "already disarmed"
        if not force and self.landed_state != LandedState.ON_GROUND:
            self.say("Disarming denied: not landed", 3)
            return False, "not landed"
        self.armed = False
        self.failsafe = False
        self.landed_state = LandedState.ON_GROUND
        self.nav_state = self.user_mode = (
            NavState.AUTO_LOITER if self.user_mode in _AUTO_TRANSIENT else self.user_mode
        )
        self.say(f"Disarmed{': ' + reason if reason else ''}", 6)
        return True, "disarmed"

    def set_mode(self, mode: NavState, t: float) -> tuple[bool, str]:
        """Request a mode; returns (accepted, reason). Refusals are temporary (PX4)."""
        if mode in (NavState.AUTO_MISSION, NavState.MANUAL, NavState.ALTCTL, NavState.ACRO,
                    NavState.STABILIZED):
            reason = f"{mode.name} not available without RC or mission"
            self.say(f"Switching to {mode.name} is not possible: {reason}", 3)
            return False, reason
        est = self._est
        needs_pos = mode in (NavState.POSCTL, NavState.AUTO_LOITER, NavState.AUTO_TAKEOFF,
                             NavState.AUTO_RTL)
        if needs_pos and (est is None or not est.position_valid):
            self.say(f"Switching to {mode.name} denied: no local position", 3)
            return False, "no local position"
        if mode in (NavState.OFFBOARD, NavState.POSCTL) and self.geofence_breached and \
                self.armed:
            self.say(f"Switching to {mode.name} denied: outside the geofence", 3)
            return False, "outside the geofence"
        if mode == NavState.OFFBOARD:
            reason = self._offboard_refusal(t)
            if reason:
                self.say(f"Switching to Offboard denied: {reason}", 3)
                return False, reason
        if mode == NavState.AUTO_TAKEOFF and not self.armed:
            return False, "not armed"
        self.user_mode = mode
        self.failsafe = False
        self._enter(mode, t)
        return True, "accepted"

    def takeoff(self, t: float, altitude_amsl_rel: float = math.nan) -> tuple[bool, str]:
        """NAV_TAKEOFF: climb to ``MIS_TAKEOFF_ALT`` (or the given height above home)."""
        if not self.armed:
            self.say("Takeoff denied: disarmed", 3)
            return False, "disarmed"
        height = altitude_amsl_rel if math.isfinite(altitude_amsl_rel) else \
            self.params["MIS_TAKEOFF_ALT"]
        self._target = self._position().copy()
        self._target[2] = self.home[2] - height
        return self.set_mode(NavState.AUTO_TAKEOFF, t)

    def land(self, t: float) -> tuple[bool, str]:
        self.user_mode = NavState.AUTO_LAND
        self._enter(NavState.AUTO_LAND, t)
        return True, "accepted"

    def reposition(self, t: float, target: np.ndarray, yaw: float = math.nan) -> tuple[bool, str]:
        """DO_REPOSITION: fly to ``target`` (NED; NaN keeps that coordinate) and hold there."""
        if not self.armed or self.landed_state == LandedState.ON_GROUND:
            return False, "not flying"
        pos = self._position()
        tgt = np.where(np.isfinite(target), target, pos)
        self.user_mode = NavState.AUTO_LOITER
        self.nav_state = NavState.AUTO_LOITER
        self.failsafe = False
        self._target = tgt
        self._target_yaw = yaw
        self._auto_sp_pos = pos.copy()
        return True, "accepted"

    def offboard_setpoint(self, t: float, sp: TrajectorySetpoint | AttitudeSetpoint) -> bool:
        """Store an offboard set-point (a keep-alive in any mode). Invalid ones are refused."""
        if isinstance(sp, TrajectorySetpoint):
            if not sp.is_valid() or not _finite_or_nan(sp):
                return False
        else:
            q_ok = np.all(np.isfinite(sp.q_d)) and abs(np.linalg.norm(sp.q_d) - 1) < 1e-2
            rates_ok = np.all(np.isfinite(sp.body_rates[:2]))
            if not (q_ok or rates_ok) or not math.isfinite(sp.thrust) or not 0 <= sp.thrust <= 1:
                return False
        self.offboard_sp = sp
        self.offboard_sp_time = t
        return True

    # ---- the tick -------------------------------------------------------------------
    def update(self, t: float, est: Estimate, thrust_sp: float
               ) -> TrajectorySetpoint | AttitudeSetpoint | None:
        """Advance the state machine; return the set-point for the controllers, or None
        for "no thrust" (disarmed, or armed on the ground waiting for a take-off)."""
        self._t = t
        self._est = est
        self._last_thrust = thrust_sp
        if not self.armed:
            if self.geofence is not None and est.position_valid:  # for the pre-arm check
                self.geofence_breached = not self.geofence.contains(est.position)
            return None
        self._auto_disarm(t)
        if not self.armed:
            return None
        self._failsafes(t, est)
        sp = self._setpoint(t, est)
        self._land_detector(t, est, sp)
        if self.landed_state == LandedState.ON_GROUND and not self._wants_takeoff(est, sp):
            return None
        return sp

    # ---- internals ------------------------------------------------------------------
    def _position(self) -> np.ndarray:
        return self._est.position if self._est is not None else self.home

    def prearm_failure(self, t: float) -> str:
        """Why arming would be refused now ("" if it would not)."""
        return self._prearm_failure(t)

    def _prearm_failure(self, t: float) -> str:
        est = self._est
        if est is None or not est.attitude_valid:
            return "attitude estimate not valid"
        needs_pos = self.user_mode in (NavState.POSCTL, NavState.AUTO_LOITER,
                                       NavState.AUTO_TAKEOFF, NavState.OFFBOARD)
        if needs_pos and not est.position_valid:
            return "no valid local position (check external vision or GPS)"
        if self.user_mode == NavState.OFFBOARD:
            reason = self._offboard_refusal(t)
            if reason:
                return reason
        if self.geofence_breached:
            return "vehicle outside the geofence"
        return ""

    def _offboard_refusal(self, t: float) -> str:
        if t - self.offboard_sp_time > self.OFFBOARD_ALIVE_S or self.offboard_sp is None:
            return "no offboard set-point stream"
        est = self._est
        if isinstance(self.offboard_sp, TrajectorySetpoint):
            if est is None or not (est.position_valid or np.all(np.isnan(
                    self.offboard_sp.position))):
                return "no local position for position set-points"
        return ""

    def _enter(self, mode: NavState, t: float) -> None:
        self.nav_state = mode
        est = self._est
        pos = self._position().copy()
        yaw = est.yaw if est is not None else 0.0
        if mode in (NavState.AUTO_LOITER, NavState.POSCTL):
            vel = est.velocity if est is not None else np.zeros(3)
            brake = vel * np.linalg.norm(vel) / (2.0 * self.params["MPC_ACC_HOR"])
            self._target = pos + brake
            self._target_yaw = yaw
            self._auto_sp_pos = pos.copy()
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
            self._target = np.array([self.home[0], self.home[1], min(pos[2], self.home[2] - 1.0)])
            self._target_yaw = yaw
            self._auto_sp_pos = pos.copy()
        elif mode == NavState.DESCEND:
            self._target_yaw = yaw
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
        if mode == NavState.DESCEND:
            return AttitudeSetpoint(euler_to_quat(0.0, 0.0, self._target_yaw),
                                    0.9 * self.params["MPC_THR_HOVER"])
        if mode in (NavState.AUTO_TAKEOFF, NavState.AUTO_LOITER, NavState.POSCTL,
                    NavState.AUTO_RTL):
            sp = self._auto_track(t)
            if mode == NavState.AUTO_TAKEOFF and abs(est.position[2] - self._target[2]) < 0.05:
                self.nav_state = self.user_mode = NavState.AUTO_LOITER
                self.say("Takeoff complete, holding", 6)
            if mode == NavState.AUTO_RTL and np.linalg.norm(est.position[:2]
                                                            - self._target[:2]) < 0.2:
                self._enter(NavState.AUTO_LAND, t)
            return sp
        return TrajectorySetpoint.hold(self._target, self._target_yaw)

    def _auto_track(self, t: float) -> TrajectorySetpoint:
        """Move the position set-point towards the target with a trapezoidal speed profile
        (cruise / take-off speed, braking at ``MPC_ACC_HOR``), as PX4's auto modes do."""
        dt = 1.0 / self.outer_hz
        if self._auto_sp_pos is None:
            self._auto_sp_pos = self._target.copy()
        delta = self._target - self._auto_sp_pos
        acc = self.params["MPC_ACC_HOR"]
        step = np.zeros(3)
        dxy = float(np.linalg.norm(delta[:2]))
        if dxy > 1e-9:
            speed = min(self.params["MPC_XY_CRUISE"], math.sqrt(2.0 * acc * dxy))
            step[:2] = delta[:2] / dxy * min(dxy, speed * dt)
        vz_max = self.params["MPC_TKO_SPEED"] if delta[2] < 0 else self.params["MPC_Z_VEL_MAX_DN"]
        vz = min(vz_max, math.sqrt(2.0 * self.Z_BRAKE_ACC * abs(delta[2])))
        step[2] = math.copysign(min(abs(delta[2]), vz * dt), delta[2])
        self._auto_sp_pos = self._auto_sp_pos + step
        sp = TrajectorySetpoint.hold(self._auto_sp_pos, self._target_yaw)
        sp.velocity = step / dt
        return sp

    def _wants_takeoff(self, est: Estimate, sp) -> bool:
        if self.nav_state == NavState.AUTO_TAKEOFF:
            return True
        if isinstance(sp, AttitudeSetpoint):
            return sp.thrust > 0.5 * self.params["MPC_THR_HOVER"] and \
                self.nav_state == NavState.OFFBOARD
        if self.nav_state == NavState.OFFBOARD and isinstance(sp, TrajectorySetpoint):
            above = np.isfinite(sp.position[2]) and sp.position[2] < est.position[2] - 0.2
            up_v = np.isfinite(sp.velocity[2]) and sp.velocity[2] < -0.1
            up_a = np.isfinite(sp.acceleration[2]) and sp.acceleration[2] < -0.1
            return bool(above or up_v or up_a)
        if self.nav_state in (NavState.AUTO_LOITER, NavState.POSCTL) and self._target is not None:
            return bool(self._target[2] < est.position[2] - 0.2)
        return False

    def _land_detector(self, t: float, est: Estimate, sp) -> None:
        hover = self.params["MPC_THR_HOVER"]
        thr_min = self.params["MPC_THR_MIN"]
        height = self.home[2] - est.position[2]
        if self.landed_state == LandedState.ON_GROUND:
            if self._wants_takeoff(est, sp):
                self.landed_state = LandedState.TAKEOFF
                self._landed_since = -math.inf
            return
        if self.landed_state == LandedState.TAKEOFF and height > 0.3:
            self.landed_state = LandedState.IN_AIR
            self._took_off = True
        low_thrust = self._last_thrust < thr_min + 0.3 * (hover - thr_min)
        still = abs(est.velocity[2]) < 0.25 and np.linalg.norm(est.velocity[:2]) < 0.5
        if self.nav_state == NavState.DESCEND and not est.velocity_valid:
            still = self._vz_steady(t, float(est.velocity[2]))
        descending_mode = self.nav_state in (NavState.AUTO_LAND, NavState.DESCEND)
        # ground contact: low thrust, or no vertical motion although a descent is commanded
        if (low_thrust or descending_mode) and still:
            if self._low_thrust_since == -math.inf:
                self._low_thrust_since = t
            if t - self._low_thrust_since > 1.0:
                self.landed_state = LandedState.ON_GROUND
                self._landed_since = t
                self._low_thrust_since = -math.inf
                self.say("Landing detected", 6)
        else:
            self._low_thrust_since = -math.inf

    DESCEND_STEADY_DVZ = 0.03  # m/s: vz change over DESCEND_WINDOW below this = on the ground
    DESCEND_WINDOW = 1.5  # s

    def _vz_steady(self, t: float, vz: float) -> bool:
        """Ground contact in an open-loop descent without a valid velocity: the
        dead-reckoned vertical velocity is biased after the impact, but it stops changing.
        In the air at 0.9 × hover thrust the vehicle keeps accelerating downwards (antx from
        4 m: still 0.08 m/s² at touchdown, 0.12 m/s over the window), on the ground the
        dead-reckoned vz drifts by ~0.01 m/s per s; so a change below
        ``DESCEND_STEADY_DVZ`` over ``DESCEND_WINDOW`` means ground contact. (From much
        higher, near the terminal speed, this would need a longer window.)"""
        t0, vz0 = self._vz_window
        if t - t0 > 2 * self.DESCEND_WINDOW:  # first call of this descent: open a window
            self._vz_window = (t, vz)
            self._vz_was_steady = False
            return False
        if t - t0 < self.DESCEND_WINDOW:
            return self._vz_was_steady
        self._vz_was_steady = abs(vz - vz0) < self.DESCEND_STEADY_DVZ
        self._vz_window = (t, vz)
        return self._vz_was_steady

    def _auto_disarm(self, t: float) -> None:
        p = self.params
        if self.landed_state != LandedState.ON_GROUND:
            return
        if self._took_off:
            delay = p["COM_DISARM_LAND"]
            if delay >= 0 and t - self._landed_since > delay:
                self.disarm(t, force=True, reason="auto disarm after landing")
        else:
            delay = p["COM_DISARM_PRFLT"]
            if delay >= 0 and t - self._armed_time > delay and self.nav_state != \
                    NavState.AUTO_TAKEOFF:
                self.disarm(t, force=True, reason="auto disarm, no take-off")

    def _failsafes(self, t: float, est: Estimate) -> None:
        flying = self.landed_state != LandedState.ON_GROUND
        # position loss in any position mode: open-loop descent
        needs_pos = self.nav_state in (NavState.AUTO_LOITER, NavState.POSCTL, NavState.AUTO_RTL,
                                       NavState.AUTO_TAKEOFF, NavState.AUTO_LAND) or (
            self.nav_state == NavState.OFFBOARD and isinstance(self.offboard_sp,
                                                               TrajectorySetpoint))
        if flying and needs_pos and not est.position_valid:
            self.failsafe = True
            self.say("Failsafe: no local position, descending", 2)
            self._enter(NavState.DESCEND, t)
            self.landed_state = LandedState.LANDING
            return
        if self.geofence is not None and self._geofence(t, est, flying):
            return
        # offboard loss: COM_OF_LOSS_T then COM_OBL_RC_ACT
        if self.nav_state == NavState.OFFBOARD and \
                t - self.offboard_sp_time > self.params["COM_OF_LOSS_T"]:
            self.failsafe = True
            action = int(self.params["COM_OBL_RC_ACT"])
            self.say("Failsafe: offboard set-points lost", 2)
            if action in (4,):
                self._enter(NavState.AUTO_LAND, t)
            elif action == 3:
                self._enter(NavState.AUTO_RTL, t)
            elif action in (6, 7):
                self.disarm(t, force=True, reason="offboard loss")
            else:  # position / altitude / manual / hold without RC: hold, then land
                self._enter(NavState.AUTO_LOITER, t)
                self._failsafe_hold_until = t + self.params["COM_FAIL_ACT_T"]
            return
        if self.failsafe and self.nav_state == NavState.AUTO_LOITER and \
                t >= self._failsafe_hold_until:
            self._failsafe_hold_until = math.inf
            self.say("Failsafe: landing", 2)
            self._enter(NavState.AUTO_LAND, t)


    def _geofence(self, t: float, est: Estimate, flying: bool) -> bool:
        """Breach of the arena box (estimated position, as PX4): ``GF_ACTION``. Returns True
        when it acted this tick."""
        inside = self.geofence.contains(est.position) or not est.position_valid
        breached, self.geofence_breached = self.geofence_breached, not inside
        if inside or breached or not flying:
            return False
        action = int(self.params["GF_ACTION"])
        if action == 0:
            return False
        self.say("Geofence breached", 2 if action > 1 else 4)
        if action == 1:
            return False
        self.failsafe = True
        if action == 3:
            self._enter(NavState.AUTO_RTL, t)
        elif action == 4:
            self.disarm(t, force=True, reason="geofence termination")
        elif action == 5:
            self.say("Failsafe: geofence, landing", 2)
            self._enter(NavState.AUTO_LAND, t)
        else:  # 2 hold; with no RC to take over, land after COM_FAIL_ACT_T
            self.say("Failsafe: geofence, holding then landing", 2)
            self._enter(NavState.AUTO_LOITER, t)
            self._failsafe_hold_until = t + self.params["COM_FAIL_ACT_T"]
        return True


_AUTO_TRANSIENT = (NavState.AUTO_LAND, NavState.AUTO_TAKEOFF, NavState.AUTO_RTL,
                   NavState.DESCEND)


def _finite_or_nan(sp: TrajectorySetpoint) -> bool:
    """No infinities and yaw either finite or NaN (NaN is "not set")."""
    arrays = (sp.position, sp.velocity, sp.acceleration)
    return all(not np.any(np.isinf(a)) for a in arrays) and not math.isinf(sp.yaw)

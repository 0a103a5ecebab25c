"""Commander core: flight modes, arming, take-off, landing, hold and offboard entry.

A clock-free state machine in PX4's terms (``docs/fcu_sim.md``). Each position-loop
tick the autopilot calls :meth:`Commander.update` with the estimate; the commander answers
with what the controllers should track: a :class:`TrajectorySetpoint`, an
:class:`AttitudeSetpoint`, or nothing (motors idle / off). As in PX4 the failsafe decisions
(:mod:`fcu_sim.failsafe`) and the landed state (:mod:`fcu_sim.land_detector`) are their own
modules; the commander applies them. Every refusal and failsafe is queued as a status text
for the MAVLink shell to send.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from fcu_sim import checks, failsafe
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.failsafe import Action
from fcu_sim.flight_tasks import AttitudeSetpoint, FlightTasks
from fcu_sim.geofence import Geofence
from fcu_sim.land_detector import LandDetector
from fcu_sim.manual_control import ManualTask, Sticks
from fcu_sim.mission import MissionExecutor
from fcu_sim.orbit import Orbit
from learnfly.px4 import LandedState, NavState, ParamStore


@dataclass
class Estimate:
    """What the commander sees of the estimator each tick."""

    position: np.ndarray
    velocity: np.ndarray
    yaw: float
    position_valid: bool
    velocity_valid: bool
    attitude_valid: bool


class Commander(FlightTasks):
    """PX4-like commander. ``t`` is sim time in seconds, passed into every call."""

    def __init__(self, params: ParamStore, outer_hz: float = 100.0,
                 home: np.ndarray | None = None, geofence: Geofence | None = None):
        self.params = params
        self.geofence = geofence  # None: no fence (the in-process default)
        self.outer_hz = outer_hz  # the rate at which the autopilot calls update()
        self.armed = False
        self.user_mode = NavState.AUTO_LOITER
        self.nav_state = NavState.AUTO_LOITER
        self.land_detector = LandDetector(params)
        self.home = np.zeros(3) if home is None else np.array(home, dtype=float)
        self.failsafe = False
        self.messages: deque[tuple[int, str]] = deque(maxlen=64)  # (MAV_SEVERITY, text)
        self.offboard_sp: TrajectorySetpoint | AttitudeSetpoint | None = None
        self.offboard_sp_time = -math.inf
        self._target: np.ndarray | None = None
        self._target_yaw = math.nan
        self._auto_sp_pos: np.ndarray | None = None
        self._armed_time = -math.inf
        self._failsafe_hold_until = math.inf
        self._last_thrust = 0.0
        self._est: Estimate | None = None
        self.geofence_breached = False
        self.mission: MissionExecutor | None = None  # the uploaded mission (AUTO.MISSION)
        self.cruise = math.nan  # DO_CHANGE_SPEED (command or mission item), m/s
        self.rally_points: list[np.ndarray] = []  # uploaded rally points, NED (AUTO.RTL)
        self.manual: Sticks | None = None  # the latest MANUAL_CONTROL (POSCTL, ALTCTL)
        self.manual_task = ManualTask()
        self.orbit_task: Orbit | None = None  # DO_ORBIT
        self._watch_key: tuple = ()  # what the failsafe watch was built for
        self._watch: failsafe.Watch | None = None

    @property
    def landed_state(self) -> LandedState:
        """MAV_LANDED_STATE, as the land detector sees it."""
        return self.land_detector.state

    @landed_state.setter
    def landed_state(self, state: LandedState) -> None:
        self.land_detector.state = state

    # ---- messages -------------------------------------------------------------------
    def say(self, text: str, severity: int = 4) -> None:
        """Queue a STATUSTEXT (MAV_SEVERITY: 2 critical, 3 error, 4 warning, 6 info)."""
        self.messages.append((severity, text))

    # ---- commands -------------------------------------------------------------------
    def arm(self, t: float, force: bool = False) -> tuple[bool, str]:
        """Arm (``force`` skips the pre-arm checks); returns (accepted, reason)."""
        if self.armed:
            return True, "already armed"
        if not force:
            reason = self.prearm_failure(t)
            if reason:
                self.say(f"Arming denied: {reason}", 3)
                return False, reason
        self.armed = True
        self._armed_time = t
        self.geofence_breached = False  # armed outside (forced): the fence acts in the air
        self.land_detector.on_arm()
        self.failsafe = False
        est = self._est
        if est is not None and est.position_valid:
            self.home = est.position.copy()
            self.home[2] = min(self.home[2], 0.0) if self.home[2] > -0.3 else self.home[2]
        self._enter(self.user_mode, t)
        self.say("Armed", 6)
        return True, "armed"

    def disarm(self, t: float, force: bool = False, reason: str = "") -> tuple[bool, str]:
        """Disarm (only landed unless ``force``); returns (accepted, reason)."""
        if not self.armed:
            return True, "already disarmed"
        if not force and self.landed_state != LandedState.ON_GROUND:
            self.say("Disarming denied: not landed", 3)
            return False, "not landed"
        self.armed = False
        self.failsafe = False
        self.land_detector.on_disarm()
        self.nav_state = self.user_mode = (
            NavState.AUTO_LOITER if self.user_mode in _AUTO_TRANSIENT else self.user_mode
        )
        self.say(f"Disarmed{': ' + reason if reason else ''}", 6)
        return True, "disarmed"

    def set_mode(self, mode: NavState, t: float) -> tuple[bool, str]:
        """Request a mode; returns (accepted, reason). Refusals are temporary (PX4)."""
        reason = checks.mode_refusal(mode, self.mission, self.orbit_task, self.manual_ok(t))
        if reason:
            self.say(f"Switching to {mode.name} is not possible: {reason}", 3)
            return False, reason
        est = self._est
        needs_pos = mode in (NavState.POSCTL, NavState.ALTCTL, NavState.AUTO_LOITER,
                             NavState.AUTO_TAKEOFF, NavState.AUTO_RTL, NavState.AUTO_MISSION)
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
        self.user_mode, self.cruise = mode, math.nan  # a DO_CHANGE_SPEED lasts one mode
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
        """NAV_LAND: descend at ``MPC_LAND_SPEED`` where the vehicle is; always accepted."""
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

    def orbit(self, t: float, orbit: Orbit) -> tuple[bool, str]:
        """DO_ORBIT: fly to the circle, then around it (:mod:`fcu_sim.orbit`)."""
        if not self.armed or self.landed_state == LandedState.ON_GROUND:
            return False, "not flying"
        self.orbit_task = orbit
        self.user_mode, self.failsafe = NavState.ORBIT, False
        self._enter(NavState.ORBIT, t)
        return True, "accepted"

    def manual_input(self, t: float, sticks: Sticks) -> bool:
        """MANUAL_CONTROL (ignored when ``COM_RC_IN_MODE`` is 0 RC only or 4 disabled)."""
        if int(self.params["COM_RC_IN_MODE"]) in (0, 4):
            return False
        self.manual = sticks
        return True

    def manual_ok(self, t: float) -> bool:
        """Manual control input newer than ``COM_RC_LOSS_T``."""
        return self.manual is not None and t - self.manual.t <= self.params["COM_RC_LOSS_T"]

    def offboard_setpoint(self, t: float, sp: TrajectorySetpoint | AttitudeSetpoint) -> bool:
        """Store an offboard set-point (a keep-alive in any mode). Invalid ones are refused."""
        if not checks.setpoint_acceptable(sp):
            return False
        self.offboard_sp = sp
        self.offboard_sp_time = t
        return True

    # ---- the tick -------------------------------------------------------------------
    def update(self, t: float, est: Estimate, thrust_sp: float
               ) -> TrajectorySetpoint | AttitudeSetpoint | None:
        """Advance the state machine; return the set-point for the controllers, or None
        for "no thrust" (disarmed, or armed on the ground waiting for a take-off)."""
        self._est = est
        self._last_thrust = thrust_sp
        if not self.armed:
            if self.fence_active() and est.position_valid:  # for the pre-arm check
                self.geofence_breached = not self.inside_fence(est.position)
            return None
        self._auto_disarm(t)
        if not self.armed:
            return None
        self._failsafes(t, est)
        sp = self._setpoint(t, est)
        wants_takeoff = self._wants_takeoff(est, sp, t)
        if self.land_detector.update(t, est.position, est.velocity, est.velocity_valid,
                                     float(self.home[2]), self.nav_state, self._last_thrust,
                                     wants_takeoff):
            self.say("Landing detected", 6)
        if self.landed_state == LandedState.ON_GROUND and not wants_takeoff:
            return None
        return sp

    # ---- internals ------------------------------------------------------------------
    def _position(self) -> np.ndarray:
        return self._est.position if self._est is not None else self.home

    def prearm_failure(self, t: float) -> str:
        """Why arming would be refused now ("" if it would not)."""
        if self.user_mode in (NavState.POSCTL, NavState.ALTCTL) and not self.manual_ok(t):
            return "no manual control input"
        return checks.prearm_failure(t, self.user_mode, self._est, self.offboard_sp,
                                     self.offboard_sp_time, self.geofence_breached)

    def _offboard_refusal(self, t: float) -> str:
        return checks.offboard_refusal(t, self.offboard_sp, self.offboard_sp_time, self._est)

    def fence_active(self) -> bool:
        """A geofence, or PX4's distance limits (``GF_MAX_HOR_DIST``, ``GF_MAX_VER_DIST``)."""
        return self.geofence is not None or self.params["GF_MAX_HOR_DIST"] > 0 or \
            self.params["GF_MAX_VER_DIST"] > 0

    def inside_fence(self, position) -> bool:
        """Inside the geofence (if any), within ``GF_MAX_HOR_DIST`` of home horizontally and
        ``GF_MAX_VER_DIST`` above it (0: no limit), as PX4's ``Geofence::checkAll``."""
        p = np.asarray(position, dtype=float)
        if not np.all(np.isfinite(p)):
            return False
        if self.geofence is not None and not self.geofence.contains(p):
            return False
        hor, ver = self.params["GF_MAX_HOR_DIST"], self.params["GF_MAX_VER_DIST"]
        if hor > 0 and float(np.linalg.norm(p[:2] - self.home[:2])) > hor:
            return False
        return not (ver > 0 and float(self.home[2] - p[2]) > ver)

    def _fence_ok(self, est: Estimate) -> bool:
        """Inside the fence, and (``GF_PREDICT``) so is where braking would stop."""
        if not self.inside_fence(est.position):
            return False
        return not int(self.params["GF_PREDICT"]) or self.inside_fence(
            Geofence.predicted(est.position, est.velocity, self.params["MPC_ACC_HOR"]))

    def _auto_disarm(self, t: float) -> None:
        p = self.params
        if self.landed_state != LandedState.ON_GROUND:
            return
        if self.land_detector.took_off:
            delay = p["COM_DISARM_LAND"]
            if delay >= 0 and t - self.land_detector.landed_since > delay:
                self.disarm(t, force=True, reason="auto disarm after landing")
        else:
            delay = p["COM_DISARM_PRFLT"]
            if delay >= 0 and t - self._armed_time > delay and self.nav_state != \
                    NavState.AUTO_TAKEOFF:
                self.disarm(t, force=True, reason="auto disarm, no take-off")

    def _failsafes(self, t: float, est: Estimate) -> None:
        """Ask :func:`fcu_sim.failsafe.evaluate` and apply its decision. The steady tick
        (nothing to decide) costs a few float comparisons: the :class:`failsafe.Watch` of
        the situation is rebuilt only when the mode, the landed state, the set-point kind,
        the failsafe flag, the fence or a parameter changes."""
        flying = self.landed_state != LandedState.ON_GROUND
        key = (self.params.version, self.nav_state, flying, type(self.offboard_sp),
               self.failsafe, self.geofence)
        if key != self._watch_key:
            self._watch_key = key
            self._watch = failsafe.watch(
                self.nav_state, flying, isinstance(self.offboard_sp, TrajectorySetpoint),
                self.failsafe, self.fence_active(),
                self.nav_state in (NavState.POSCTL, NavState.ALTCTL), self.params)
        if self._watch.calm(t, est.position_valid, self.offboard_sp_time,
                            self._failsafe_hold_until):
            return
        d = failsafe.evaluate(failsafe.Situation(
            t=t, nav_state=self.nav_state, flying=flying,
            position_valid=est.position_valid,
            offboard_position_setpoints=isinstance(self.offboard_sp, TrajectorySetpoint),
            offboard_sp_time=self.offboard_sp_time, active=self.failsafe,
            hold_until=self._failsafe_hold_until,
            geofence_contains=self._fence_ok(est) if self.fence_active() else None,
            geofence_breached=self.geofence_breached,
            manual_lost=self.nav_state in (NavState.POSCTL, NavState.ALTCTL)
            and not self.manual_ok(t)), self.params)
        for severity, text in d.messages:
            self.say(text, severity)
        if d.geofence_breached is not None:
            self.geofence_breached = d.geofence_breached
        if d.action is Action.NONE:
            return
        self.failsafe = True
        if d.hold_until is not None:
            self._failsafe_hold_until = d.hold_until
        if d.action is Action.DESCEND:
            self._enter(NavState.DESCEND, t)
            self.landed_state = LandedState.LANDING
        elif d.action is Action.HOLD_THEN_LAND:
            self._enter(NavState.AUTO_LOITER, t)
        elif d.action is Action.LAND:
            self._enter(NavState.AUTO_LAND, t)
        elif d.action is Action.RTL:
            self._enter(NavState.AUTO_RTL, t)
        else:  # TERMINATE
            self.disarm(t, force=True, reason=d.reason)


_AUTO_TRANSIENT = (NavState.AUTO_LAND, NavState.AUTO_TAKEOFF, NavState.AUTO_RTL,
                   NavState.DESCEND, NavState.AUTO_MISSION, NavState.ORBIT)

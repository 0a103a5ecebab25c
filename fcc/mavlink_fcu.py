"""The FCU through plain MAVLink messages, as MAVSDK speaks to it, on sim time (pure).

:class:`MavlinkFcu` is the FCC's lockstep FCU side and the in-process arena's: typed
actions become the MAVLink messages MAVSDK 4.1.0 sends for the calls
:class:`fcc.mavsdk_executor.MavsdkExecutor` makes (fields from :mod:`fcc.mavlink_encoding`,
float32 as on the wire), and the FCU's messages become the :class:`fcc.core.FcuDigest`
MAVSDK's Telemetry plugin would give:

* VisionPose / PositionSetpoint / AttitudeSetpoint -> VISION_POSITION_ESTIMATE /
  SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET;
* Arm / Disarm -> COMMAND_LONG COMPONENT_ARM_DISARM; Land -> NAV_LAND; Takeoff(h) ->
  PARAM_SET MIS_TAKEOFF_ALT = h, then NAV_TAKEOFF with NaN parameters (MAVSDK's
  ``set_takeoff_altitude`` + ``takeoff``); StartOffboard -> DO_SET_MODE OFFBOARD, asked
  again :data:`OFFBOARD_RETRY` s of sim time after a refusal (``Offboard.start`` raising);
* HEARTBEAT -> armed and mode, EXTENDED_SYS_STATE -> in air (landed state TAKEOFF, IN_AIR or
  LANDING, as MAVSDK), LOCAL_POSITION_NED -> position and velocity.

No sockets and no clocks: the shell passes each received message to :meth:`on_message`,
calls :meth:`execute` / :meth:`tick` with sim time and sends what :meth:`take` returns.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcc import actions as act
from fcc import mavlink_encoding as enc
from fcc.core import FcuDigest
from learnfly.px4 import LandedState, NavState

OFFBOARD_RETRY = 0.2  # s of sim time between two OFFBOARD requests after a refusal
_IN_AIR = (LandedState.TAKEOFF, LandedState.IN_AIR, LandedState.LANDING)
_NAN7 = (math.nan,) * 7


class MavlinkFcu:
    """One FCU (system ``target``) seen and commanded through MAVLink messages."""

    def __init__(self, target_system: int = 1, target_component: int = 1):
        self.ts, self.tc = target_system, target_component
        self.outbox: list = []
        self.armed = False
        self.in_air = False
        self.mode = "UNKNOWN"
        self.heard = False
        self.position = np.full(3, math.nan)
        self.velocity = np.full(3, math.nan)
        self.offboard_wanted = False
        self.offboard_pending = False  # a DO_SET_MODE waits for its COMMAND_ACK
        self.offboard_active = False
        self._retry_at = -math.inf
        self.refusals: list[str] = []  # COMMAND_ACKs that refused, as text

    # ---- in --------------------------------------------------------------------------
    def on_message(self, m, t: float) -> None:
        """One message from the FCU."""
        kind = m.get_type()
        if kind == "HEARTBEAT" and m.autopilot != mav.MAV_AUTOPILOT_INVALID:
            self.heard = True
            self.armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            state = NavState.from_main_sub((m.custom_mode >> 16) & 0xFF,
                                           (m.custom_mode >> 24) & 0xFF)
            self.mode = state.name if state is not None else "UNKNOWN"
            if state is not NavState.OFFBOARD and not self.offboard_pending:
                self.offboard_active = False
        elif kind == "EXTENDED_SYS_STATE":
            self.in_air = m.landed_state in _IN_AIR
        elif kind == "LOCAL_POSITION_NED":
            self.position = np.array([m.x, m.y, m.z], dtype=float)
            self.velocity = np.array([m.vx, m.vy, m.vz], dtype=float)
        elif kind == "COMMAND_ACK" and m.command == mav.MAV_CMD_DO_SET_MODE \
                and self.offboard_pending:
            self.offboard_pending = False
            if m.result == mav.MAV_RESULT_ACCEPTED:
                self.offboard_active = True
                self.mode = NavState.OFFBOARD.name
            else:
                self.offboard_wanted = True
                self._retry_at = t + OFFBOARD_RETRY
                self.refusals.append(f"{t:.2f} offboard refused by the FCU (result {m.result})")
        elif kind == "COMMAND_ACK" and m.result not in (mav.MAV_RESULT_ACCEPTED,
                                                        mav.MAV_RESULT_IN_PROGRESS):
            self.refusals.append(f"{t:.2f} command {m.command} refused by the FCU "
                                 f"(result {m.result})")

    def digest(self) -> FcuDigest | None:
        """What MAVSDK's Telemetry would report (None before the first heartbeat)."""
        if not self.heard:
            return None
        return FcuDigest(armed=self.armed, in_air=self.in_air, mode=self.mode,
                         position=self.position.copy(), velocity=self.velocity.copy())

    # ---- out -------------------------------------------------------------------------
    def _command(self, command: int, params=_NAN7) -> None:
        self.outbox.append(mav.MAVLink_command_long_message(self.ts, self.tc, command, 0,
                                                            *params))

    def execute(self, a: act.Action, t: float) -> None:
        """Queue the messages MAVSDK sends for action ``a``."""
        match a:
            case act.VisionPose():
                f = enc.encode(a)
                self.outbox.append(mav.MAVLink_vision_position_estimate_message(
                    f.usec, f.x, f.y, f.z, f.roll, f.pitch, f.yaw, list(f.covariance),
                    f.reset_counter))
            case act.PositionSetpoint():
                f = enc.encode(a)
                self.outbox.append(mav.MAVLink_set_position_target_local_ned_message(
                    0, self.ts, self.tc, f.coordinate_frame, f.type_mask, f.x, f.y, f.z,
                    f.vx, f.vy, f.vz, f.afx, f.afy, f.afz, f.yaw, f.yaw_rate))
            case act.AttitudeSetpoint():
                f = enc.encode(a)
                self.outbox.append(mav.MAVLink_set_attitude_target_message(
                    0, self.ts, self.tc, f.type_mask, list(f.q), f.body_roll_rate,
                    f.body_pitch_rate, f.body_yaw_rate, f.thrust))  # thrust_body: not in
                # pymavlink's common.xml (MAVSDK sends zeros there)
            case act.StartOffboard():
                self.offboard_wanted = True
                self.tick(t)
            case act.Arm():
                self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,) + (0.0,) * 6)
            case act.Disarm():
                self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (0.0,) * 7)
            case act.Takeoff(altitude=alt):
                self.outbox.append(mav.MAVLink_param_set_message(
                    self.ts, self.tc, b"MIS_TAKEOFF_ALT", enc.f32(alt),
                    mav.MAV_PARAM_TYPE_REAL32))
                self._command(mav.MAV_CMD_NAV_TAKEOFF)
            case act.Land():
                self.offboard_wanted = self.offboard_active = False
                self._command(mav.MAV_CMD_NAV_LAND)
            case _:
                raise TypeError(f"not an FCC action: {a!r}")

    def tick(self, t: float) -> None:
        """Ask for OFFBOARD if it is wanted, not active, not asked, and not refused within
        :data:`OFFBOARD_RETRY`."""
        if self.offboard_wanted and not self.offboard_active and not self.offboard_pending \
                and t >= self._retry_at:
            self.offboard_wanted = False
            self.offboard_pending = True
            main, sub = NavState.OFFBOARD.main_sub
            self._command(mav.MAV_CMD_DO_SET_MODE,
                          (float(mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main),
                           float(sub), 0.0, 0.0, 0.0, 0.0))

    def take(self) -> list:
        """The queued messages, oldest first (the queue is emptied)."""
        out, self.outbox = self.outbox, []
        return out


__all__ = ["OFFBOARD_RETRY", "MavlinkFcu"]

"""Telemetry messages built from the simulation's state (pure: reads, never mutates).

Everything an autopilot reports is the *estimate* (as PX4: LOCAL_POSITION_NED is EKF2's
output), except the battery, which is a constant full 3S pack.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.commander import AttitudeSetpoint
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.estimator import EV_HPOS, EV_VPOS
from fcu_sim.mavlink.extra_messages import ProtocolVersionMessage
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.mavlink.telemetry_more import MoreTelemetry
from fcu_sim.physics.rotation import quat_to_euler

PX4_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255  # v1.14.0 release (as PX4 encodes it)
CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mav.MAV_PROTOCOL_CAPABILITY_FTP | mav.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
)  # honest: each is implemented (FTP read-only, fence and rally enforced)
_AUTO_FLAGS = (mav.MAV_MODE_FLAG_AUTO_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
               | mav.MAV_MODE_FLAG_STABILIZE_ENABLED)
_MANUAL_FLAGS = mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
S = mav  # short alias for the sensor bits below
_SENSORS_BASE = (S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                 | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_AHRS)
_CONTROLS = (S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
             | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
             | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
             | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)


def _f(x: float) -> float:
    return float(x) if math.isfinite(x) else math.nan


class TelemetryBuilder:
    """``build(msg_id, t, wall_unix)`` -> a pymavlink message, or None if unknown."""

    def __init__(self, sim, origin: GeodeticOrigin, instance: int = 0):
        self.sim = sim
        self.origin = origin
        self.instance = instance
        self._builders = {
            0: self.heartbeat, 1: self.sys_status, 2: self.system_time,
            245: self.extended_sys_state, 32: self.local_position_ned,
            33: self.global_position_int, 31: self.attitude_quaternion, 30: self.attitude,
            242: self.home_position, 24: self.gps_raw_int, 147: self.battery_status,
            74: self.vfr_hud, 83: self.attitude_target, 85: self.position_target_local_ned,
            148: self.autopilot_version, 49: self.gps_global_origin,
            300: self.protocol_version,
            **MoreTelemetry(self).builders(),
        }

    def register(self, msg_id: int, fn) -> None:
        """Add a builder ``fn(t, wall)`` for a message whose state lives elsewhere."""
        self._builders[msg_id] = fn

    def known(self, msg_id: int) -> bool:
        return msg_id in self._builders

    def build(self, msg_id: int, t: float, wall_unix: float = 0.0):
        """The message, or None if unknown or not due now (a global position without a
        valid local estimate, as EKF2 publishes none)."""
        fn = self._builders.get(msg_id)
        return None if fn is None else fn(t, wall_unix)

    # ---- global position (external vision + a geodetic origin, as EKF2) ---------------
    def global_valid(self) -> bool:
        """EKF2's global position is valid when the local one is and an origin is set
        (the vehicle/arena origin at start, or SET_GPS_GLOBAL_ORIGIN)."""
        return self.origin is not None and bool(self.sim.estimate.position_valid)

    def gps_reported(self) -> bool:
        """A GPS shown in SYS_STATUS / GPS_RAW_INT: ``SYS_HAS_GPS`` = 1 (PX4's default).
        fcu-sim models no receiver: the 'GPS' is the global position estimate, as an
        indoor PX4 fed a fake GPS from mocap; ``SYS_HAS_GPS`` = 0 is PX4 with EV only."""
        return int(self.sim.params["SYS_HAS_GPS"]) == 1

    # ---- state ----------------------------------------------------------------------
    def base_mode(self) -> int:
        cmd = self.sim.commander
        mode = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if cmd.armed:
            mode |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        main = cmd.nav_state.main_sub[0]
        if main in (4, 6):
            mode |= _AUTO_FLAGS
        elif main in (1, 2, 3, 5, 7):
            mode |= _MANUAL_FLAGS
        return mode

    def system_status(self) -> int:
        cmd = self.sim.commander
        if cmd.failsafe:
            return mav.MAV_STATE_CRITICAL
        return mav.MAV_STATE_ACTIVE if cmd.armed else mav.MAV_STATE_STANDBY

    # ---- messages -------------------------------------------------------------------
    def heartbeat(self, t, wall):
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, self.base_mode(),
            self.sim.commander.nav_state.custom_mode, self.system_status(), 3)

    def sys_status(self, t, wall):
        sim = self.sim
        st = sim.autopilot.estimator.status
        ev = int(sim.params["EKF2_EV_CTRL"]) & (EV_HPOS | EV_VPOS)
        pos_bit = S.MAV_SYS_STATUS_SENSOR_VISION_POSITION if ev else S.MAV_SYS_STATUS_SENSOR_GPS
        present = _SENSORS_BASE | pos_bit | _CONTROLS | S.MAV_SYS_STATUS_PREARM_CHECK
        health = _SENSORS_BASE | _CONTROLS
        if sim.commander.fence_active():
            present |= S.MAV_SYS_STATUS_GEOFENCE
            if not sim.commander.geofence_breached:
                health |= S.MAV_SYS_STATUS_GEOFENCE
        if st.local_position_valid:
            health |= pos_bit
        if self.gps_reported():  # MAVSDK: is_global_position_ok = GPS present and healthy
            present |= S.MAV_SYS_STATUS_SENSOR_GPS
            if self.global_valid():
                health |= S.MAV_SYS_STATUS_SENSOR_GPS
        if not sim.commander.prearm_failure(t):
            health |= S.MAV_SYS_STATUS_PREARM_CHECK
        return mav.MAVLink_sys_status_message(present, present, health, 200, 12600, -1, 100,
                                              0, 0, 0, 0, 0, 0)

    def system_time(self, t, wall):
        return mav.MAVLink_system_time_message(int(wall * 1e6), int(t * 1e3) & 0xFFFFFFFF)

    def extended_sys_state(self, t, wall):
        return mav.MAVLink_extended_sys_state_message(
            mav.MAV_VTOL_STATE_UNDEFINED, int(self.sim.commander.landed_state))

    def local_position_ned(self, t, wall):
        e = self.sim.estimate
        p, v = e.position, e.velocity
        return mav.MAVLink_local_position_ned_message(int(t * 1e3) & 0xFFFFFFFF, *map(float, p),
                                                      *map(float, v))

    def global_position_int(self, t, wall):
        if not self.global_valid():
            return None
        e = self.sim.estimate
        lat, lon, alt = self.origin.to_geodetic(e.position)
        home = self.sim.commander.home
        hdg = round(math.degrees(e.yaw) * 100) % 36000
        v = e.velocity * 100
        return mav.MAVLink_global_position_int_message(
            int(t * 1e3) & 0xFFFFFFFF, round(lat * 1e7), round(lon * 1e7), round(alt * 1e3),
            round((home[2] - e.position[2]) * 1e3), *(int(np.clip(x, -32767, 32767)) for x in v),
            hdg)

    def attitude_quaternion(self, t, wall):
        est = self.sim.autopilot.estimator
        return mav.MAVLink_attitude_quaternion_message(
            int(t * 1e3) & 0xFFFFFFFF, *map(float, est.q), *map(float, est.rates), [0.0] * 4)

    def attitude(self, t, wall):
        est = self.sim.autopilot.estimator
        roll, pitch, yaw = quat_to_euler(est.q)
        return mav.MAVLink_attitude_message(int(t * 1e3) & 0xFFFFFFFF, roll, pitch, yaw,
                                            *map(float, est.rates))

    def home_position(self, t, wall):
        home = self.sim.commander.home
        lat, lon, alt = self.origin.to_geodetic(home)
        return mav.MAVLink_home_position_message(
            round(lat * 1e7), round(lon * 1e7), round(alt * 1e3), *map(float, home),
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(t * 1e6))

    def gps_raw_int(self, t, wall):
        e = self.sim.estimate
        lat, lon, alt = self.origin.to_geodetic(e.position)
        fix = (3 if self.global_valid() else 1) if self.gps_reported() else 0  # 0 = NO_GPS
        vel = round(float(np.linalg.norm(e.velocity[:2])) * 100)
        cog = round(math.degrees(math.atan2(e.velocity[1], e.velocity[0])) * 100) % 36000
        return mav.MAVLink_gps_raw_int_message(int(t * 1e6), fix, round(lat * 1e7),
                                               round(lon * 1e7), round(alt * 1e3), 80, 120,
                                               min(vel, 65534), cog, 12)

    def battery_status(self, t, wall):
        return mav.MAVLink_battery_status_message(
            0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767,
            [4200, 4200, 4200] + [65535] * 7, -1, -1, -1, 100)

    def vfr_hud(self, t, wall):
        e = self.sim.estimate
        _, _, alt = self.origin.to_geodetic(e.position)
        gs = float(np.linalg.norm(e.velocity[:2]))
        hdg = round(math.degrees(e.yaw)) % 360
        thr = round(100 * float(self.sim.autopilot.thrust_sp))
        return mav.MAVLink_vfr_hud_message(gs, gs, hdg, thr, alt, float(-e.velocity[2]))

    def attitude_target(self, t, wall):
        ap = self.sim.autopilot
        return mav.MAVLink_attitude_target_message(int(t * 1e3) & 0xFFFFFFFF, 0,
                                                   [float(x) for x in ap.q_sp],
                                                   *map(float, ap.rate_sp), float(ap.thrust_sp))

    def position_target_local_ned(self, t, wall):
        sp = self.sim.autopilot.active_setpoint
        mask = 0
        p = v = a = np.full(3, math.nan)
        yaw = yaw_rate = math.nan
        if isinstance(sp, TrajectorySetpoint):
            p, v, a, yaw, yaw_rate = sp.position, sp.velocity, sp.acceleration, sp.yaw, \
                sp.yawspeed
        for k in range(3):
            mask |= (1 << k) if not math.isfinite(p[k]) else 0
            mask |= (8 << k) if not math.isfinite(v[k]) else 0
            mask |= (64 << k) if not math.isfinite(a[k]) else 0
        mask |= 1024 if not math.isfinite(yaw) else 0
        mask |= 2048 if not math.isfinite(yaw_rate) else 0
        if isinstance(sp, AttitudeSetpoint) or sp is None:
            mask = 0xFFF & ~512
        return mav.MAVLink_position_target_local_ned_message(
            int(t * 1e3) & 0xFFFFFFFF, mav.MAV_FRAME_LOCAL_NED, mask, *map(_f, p), *map(_f, v),
            *map(_f, a), _f(yaw), _f(yaw_rate))

    def gps_global_origin(self, t, wall):
        o = self.origin
        return mav.MAVLink_gps_global_origin_message(
            round(o.lat_deg * 1e7), round(o.lon_deg * 1e7), round(o.alt_m * 1e3), int(t * 1e6))

    def protocol_version(self, t, wall):
        """PROTOCOL_VERSION as PX4: MAVLink 2 (200), 1 (100) the minimum; no hashes."""
        return ProtocolVersionMessage(200, 100, 200, [0] * 8, [0] * 8)

    def autopilot_version(self, t, wall):
        uid = 0x4C46_0000_0000 + self.instance  # "LF" + instance: distinct per instance
        return mav.MAVLink_autopilot_version_message(
            CAPABILITIES, PX4_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, uid)


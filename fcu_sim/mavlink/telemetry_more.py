"""The second wave of PX4 SITL streams (pure: reads the simulation, never mutates it).

SERVO_OUTPUT_RAW, RC_CHANNELS, ALTITUDE, ESTIMATOR_STATUS, VIBRATION,
NAV_CONTROLLER_OUTPUT, HIGHRES_IMU, ODOMETRY and the autopilot-initiated TIMESYNC, built as
PX4 v1.14's ``src/modules/mavlink/streams/*.hpp`` fill them, from what the simulation
has. Where it has less than PX4 the field says so: RC_CHANNELS reports no RC (0 channels,
RSSI 0; PX4 SITL has none either), HIGHRES_IMU's accelerometer is the estimator's mean
specific force of the last filter step (the raw samples are not kept), its magnetometer
and pressure are the ideal field and ISA pressure at the estimate, VIBRATION is the IMU
model's white-noise standard deviation (no airframe vibration is modelled).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcu_sim.physics.rotation import quat_to_dcm, quat_to_euler

G = 9.81
PWM_MIN, PWM_MAX, PWM_DISARMED = 1000, 2000, 900  # PX4 SITL's PWM_MAIN_MIN/MAX/DIS
EARTH_FIELD_NED = np.array([0.21, 0.0, 0.43])  # gauss, a mid-latitude field (ideal mag)
_HIRES_FIELDS = 0b1_1111_1111_1111  # x/y/z acc, gyro, mag, abs/diff pressure, alt, temp
# ESTIMATOR_STATUS flags (ESTIMATOR_STATUS_FLAGS) set while the local estimate is valid
_EST_OK = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_VELOCITY_VERT
           | mav.ESTIMATOR_POS_HORIZ_REL | mav.ESTIMATOR_POS_VERT_ABS
           | mav.ESTIMATOR_PRED_POS_HORIZ_REL)
_EST_GLOBAL = mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_PRED_POS_HORIZ_ABS


def _ms(t: float) -> int:
    return int(t * 1e3) & 0xFFFFFFFF


class MoreTelemetry:
    """Builders ``fn(t, wall)`` for :meth:`TelemetryBuilder.register`."""

    def __init__(self, telemetry):
        self.tel = telemetry
        self.sim = telemetry.sim

    def builders(self) -> dict:
        return {36: self.servo_output_raw, 65: self.rc_channels, 141: self.altitude,
                230: self.estimator_status, 241: self.vibration,
                62: self.nav_controller_output, 105: self.highres_imu, 331: self.odometry,
                111: self.timesync}

    def servo_output_raw(self, t, wall):
        """The four motor outputs as PWM (PX4 SITL: 1000-2000, 900 disarmed)."""
        ap = self.sim.autopilot
        armed = self.sim.commander.armed
        pwm = [round(PWM_MIN + (PWM_MAX - PWM_MIN) * float(np.clip(m, 0, 1))) if armed
               else PWM_DISARMED for m in ap.motors[:4]]
        return mav.MAVLink_servo_output_raw_message(int(t * 1e6) & 0xFFFFFFFF, 0, *pwm,
                                                    *([0] * 4), *([0] * 8))

    def rc_channels(self, t, wall):
        """No RC receiver: 0 channels, every channel UINT16_MAX, RSSI 0."""
        return mav.MAVLink_rc_channels_message(_ms(t), 0, *([65535] * 18), 0)

    def altitude(self, t, wall):
        e = self.sim.estimate
        amsl = self.tel.origin.alt_m - float(e.position[2])
        rel = float(self.sim.commander.home[2] - e.position[2])
        return mav.MAVLink_altitude_message(int(t * 1e6), amsl, amsl, -float(e.position[2]),
                                            rel, math.nan, math.nan)

    def estimator_status(self, t, wall):
        st = self.sim.autopilot.estimator.status
        flags = _EST_OK if st.local_position_valid else (
            mav.ESTIMATOR_ATTITUDE if st.attitude_valid else 0)
        if st.local_position_valid and self.tel.global_valid():
            flags |= _EST_GLOBAL
        if st.dead_reckoning:
            flags |= mav.ESTIMATOR_CONST_POS_MODE
        acc = 0.01 if st.local_position_valid else 10.0  # m: EV at mocap accuracy
        # vel, pos_horiz, pos_vert, mag, hagl, tas test ratios; horizontal, vertical accuracy
        return mav.MAVLink_estimator_status_message(int(t * 1e6), flags, 0.1, 0.1, 0.1, 0.0,
                                                    0.0, 0.0, acc, acc)

    def vibration(self, t, wall):
        """The IMU model's accelerometer white-noise std per axis (m/s²); no clipping."""
        std = float(self.sim.imu.accel_std)
        return mav.MAVLink_vibration_message(int(t * 1e6), std, std, std, 0, 0, 0)

    def nav_controller_output(self, t, wall):
        """Roll and pitch set-points (deg), bearing to the target and its distance."""
        ap, e, cmd = self.sim.autopilot, self.sim.estimate, self.sim.commander
        roll, pitch, yaw = (math.degrees(a) for a in quat_to_euler(ap.q_sp))
        tgt = cmd._target
        dist, bearing, alt_err = 0.0, round(yaw), 0.0
        if tgt is not None and np.all(np.isfinite(tgt)):
            d = tgt - e.position
            dist = float(np.linalg.norm(d[:2]))
            bearing = round(math.degrees(math.atan2(d[1], d[0])))
            alt_err = float(-d[2])
        return mav.MAVLink_nav_controller_output_message(
            roll, pitch, round(yaw), bearing, min(round(dist), 65535), alt_err, 0.0, 0.0)

    def highres_imu(self, t, wall):
        est = self.sim.autopilot.estimator
        r = quat_to_dcm(est.q)  # body -> NED
        accel = r.T @ (est.acc_ned - np.array([0.0, 0.0, G]))  # specific force, FRD
        gyro = est.rates + est.gyro_bias
        mag = r.T @ EARTH_FIELD_NED
        alt = self.tel.origin.alt_m - float(est.position[2])
        pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588  # hPa, ISA
        return mav.MAVLink_highres_imu_message(
            int(t * 1e6), *map(float, accel), *map(float, gyro), *map(float, mag), pressure,
            0.0, alt, 25.0, _HIRES_FIELDS, 0)

    def odometry(self, t, wall):
        """EKF2's odometry: LOCAL_NED pose, body-FRD velocity (as PX4's ODOMETRY stream)."""
        est = self.sim.autopilot.estimator
        e = self.sim.estimate
        v_body = quat_to_dcm(est.q).T @ e.velocity
        nan21 = [math.nan] * 21
        return mav.MAVLink_odometry_message(
            int(t * 1e6), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD,
            *map(float, e.position), [float(x) for x in est.q], *map(float, v_body),
            *map(float, est.rates), nan21, nan21, 0, mav.MAV_ESTIMATOR_TYPE_AUTOPILOT, 0)

    def timesync(self, t, wall):
        """An autopilot-initiated TIMESYNC request (tc1 = 0, ts1 = sim time in ns)."""
        return mav.MAVLink_timesync_message(0, int(t * 1e9))

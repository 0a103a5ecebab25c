"""State estimator: IMU prediction fused with external vision or a GPS-like position.

Two parts, as a small EKF2 stand-in:

* **attitude** -- gyro integration with bias estimation, corrected towards the measured
  specific force (minus the kinematic acceleration estimated by the position filter, so
  that manoeuvres do not bias the tilt) and towards a heading source (vision yaw when
  ``EKF2_EV_CTRL`` bit 8 is set, else a magnetometer-like true heading with noise);
* **position / velocity / accelerometer bias** -- a linear Kalman filter (:mod:`.kalman`,
  equal to filterpy's on the same model) with the rotated specific force as input and
  position fixes from vision (``EKF2_EV_CTRL`` bits 1 and 2, noise ``EKF2_EVP_NOISE``) or,
  with no vision configured, from the GPS-like sensor (``EKF2_GPS_CTRL``,
  ``EKF2_GPS_P_NOISE``).

Validity flags follow EKF2's: the local position is valid while an aiding source has been
fused within ``EKF2_NOAID_TOUT``; after that the filter keeps predicting (dead reckoning)
and reports the position invalid, which the commander acts upon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fcu_sim import kalman
from fcu_sim.physics.rotation import (
    quat_multiply_t,
    quat_to_euler,
    wrap_pi,
)
from fcu_sim.physics.sensors import PositionSample
from learnfly.px4 import ParamStore

G = 9.81
EV_HPOS, EV_VPOS, EV_VEL, EV_YAW = 1, 2, 4, 8
GPS_HPOS, GPS_ALT = 1, 2


@dataclass
class EstimatorStatus:
    attitude_valid: bool = False
    local_position_valid: bool = False
    local_velocity_valid: bool = False
    z_valid: bool = False
    yaw_aligned: bool = False
    vision_fused: bool = False
    gps_fused: bool = False
    dead_reckoning: bool = False
    time_last_aiding: float = -math.inf


class Estimator:
    """Stepped estimator. Call :meth:`predict_attitude` at the IMU rate,
    :meth:`predict_position` at the filter rate and :meth:`fuse_position` on each fix."""

    K_TILT = 2.0  # rad/s per rad: tilt correction (time constant 0.5 s)
    K_BIAS = 0.02  # 1/s²: gyro-bias learning; slow (tilt and accel bias are not separable)

    def __init__(self, params: ParamStore, q0: np.ndarray | None = None):
        self.params = params
        self.q = np.array([1.0, 0.0, 0.0, 0.0]) if q0 is None else np.array(q0, dtype=float)
        self.gyro_bias = np.zeros(3)
        self.rates = np.zeros(3)
        self.x = np.zeros((3, 3))  # per NED axis: position, velocity, accelerometer bias
        self.P = np.zeros((3, 3, 3))
        self.P[:] = np.diag([1.0, 0.25, 0.01])
        self._dt = -1.0
        self.acc_ned = np.zeros(3)  # kinematic acceleration estimate (NED)
        self._fusion_version = -1  # ParamStore.version of _fusions (see _fusion)
        self._fusions: dict[str, tuple[np.ndarray, float, bool] | None] = {}
        self._acc = np.zeros(4)  # rotated specific force summed since the last predict; count
        self.status = EstimatorStatus(attitude_valid=True)
        self._t = 0.0

    # ---- attitude -------------------------------------------------------------------
    def predict_attitude(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Integrate the gyro and correct the tilt with the specific force (in place)."""
        attitude_predict(self.q, self.gyro_bias, self.rates, self.acc_ned, self._acc,
                         np.asarray(gyro, dtype=float), np.asarray(accel, dtype=float), dt,
                         self.K_TILT, self.K_BIAS)

    def fuse_yaw(self, yaw_meas: float, dt_since: float = 0.02) -> None:
        """Pull the heading towards a yaw measurement (complementary, ~1 s time constant)."""
        gain = min(1.0, 2.0 * dt_since) if self.status.yaw_aligned else 1.0
        yaw_pull(self.q, float(yaw_meas), gain)
        self.status.yaw_aligned = True

    # ---- position -------------------------------------------------------------------
    def predict_position(self, t: float, dt: float) -> None:
        """Propagate p, v, accelerometer bias with the mean rotated specific force."""
        self._t = t
        if self._acc[3] == 0:
            return
        if dt != self._dt:
            self._set_dt(dt)
        position_predict(self.x, self.P, self._F, self._B, self._Q, self._acc, self.acc_ned)
        timeout = self.params["EKF2_NOAID_TOUT"] * 1e-6
        aided = (t - self.status.time_last_aiding) <= timeout
        st = self.status
        st.dead_reckoning = not aided and st.time_last_aiding > -math.inf
        st.local_position_valid = aided
        st.local_velocity_valid = aided
        st.z_valid = aided

    def _set_dt(self, dt: float) -> None:
        self._dt = dt
        self._F, self._B = kalman.transition(dt)
        self._Q = kalman.process_noise(dt, self.params["EKF2_ACC_NOISE"], 1e-3)

    def fuse_position(self, sample: PositionSample, source: str) -> bool:
        """Fuse a position fix from ``source`` ('vision' or 'gps'); return True if used."""
        fusion = self._fusion(source)
        if fusion is None:
            return False  # vision configured: the GPS-like source is off
        mask, r, fuse_yaw = fusion
        if fuse_yaw and math.isfinite(sample.yaw):
            self.fuse_yaw(sample.yaw)
        if not position_fuse(self.x, self.P, np.asarray(sample.position, dtype=float), mask, r):
            return False
        st = self.status
        st.time_last_aiding = self._t
        st.vision_fused = source == "vision"
        st.gps_fused = source == "gps"
        return True

    def _fusion(self, source: str) -> tuple[np.ndarray, float, bool] | None:
        """How a fix from ``source`` is fused, from the parameters (rebuilt when one
        changes): the axes (vision ``EKF2_EV_CTRL`` bits 1, 2; GPS ``EKF2_GPS_CTRL`` bits
        1, 2), the variance (``EKF2_EVP_NOISE`` / ``EKF2_GPS_P_NOISE`` squared) and whether
        the vision yaw is fused (bit 8); None for GPS while vision is configured."""
        p = self.params
        if self._fusion_version != p.version:
            ev = int(p["EKF2_EV_CTRL"])
            gps = int(p["EKF2_GPS_CTRL"])
            std_ev, std_gps = p["EKF2_EVP_NOISE"], p["EKF2_GPS_P_NOISE"]
            self._fusions = {
                "vision": (np.array([ev & EV_HPOS, ev & EV_HPOS, ev & EV_VPOS]) != 0,
                           std_ev * std_ev, bool(ev & EV_YAW)),
                "gps": None if ev & (EV_HPOS | EV_VPOS) else (
                    np.array([gps & GPS_HPOS, gps & GPS_HPOS, gps & GPS_ALT]) != 0,
                    std_gps * std_gps, False)}
            self._fusion_version = p.version
        return self._fusions["vision" if source == "vision" else "gps"]

    # ---- outputs --------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        return self.x[:, 0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[:, 1].copy()

    @property
    def yaw(self) -> float:
        return quat_to_euler(self.q)[2]


@njit(cache=True)
def complementary_step(q, gyro_bias, gyro, accel, acc_ned, dt, k_tilt, k_bias):
    """One attitude step: rotate the estimate so that the expected specific force
    ``Rᵀ(a − g)`` moves towards the measured one (P gain ``k_tilt``), learn the gyro bias
    (I gain ``k_bias``), integrate. Returns ``(q, gyro_bias, rates, R f_meas)``."""
    qn, bn, rates, acc = q.copy(), gyro_bias.copy(), np.empty(3), np.zeros(4)
    attitude_predict(qn, bn, rates, acc_ned, acc, gyro, accel, dt, k_tilt, k_bias)
    return qn, bn, rates, acc[:3].copy()


@njit(cache=True, inline="always")
def attitude_predict(q, gyro_bias, rates, acc_ned, acc, gyro, accel, dt, k_tilt, k_bias):
    """:func:`complementary_step` in place on the estimator's arrays (in registers, no
    allocation); accumulates the rotated specific force ``R f_meas`` in ``acc`` (sum,
    count) for the next position prediction."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    # R (body -> world), as quat_to_dcm
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    a0, a1, a2 = acc_ned[0], acc_ned[1], acc_ned[2] - G
    e0 = r00 * a0 + r10 * a1 + r20 * a2  # f_expected = Rᵀ (a − g)
    e1 = r01 * a0 + r11 * a1 + r21 * a2
    e2 = r02 * a0 + r12 * a1 + r22 * a2
    m0, m1, m2 = accel[0], accel[1], accel[2]
    o0, o1, o2 = gyro[0] - gyro_bias[0], gyro[1] - gyro_bias[1], gyro[2] - gyro_bias[2]
    n_m = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    n_e = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if n_m > 1e-3 and n_e > 1e-3:
        u0, u1, u2 = m0 / n_m, m1 / n_m, m2 / n_m
        v0, v1, v2 = e0 / n_e, e1 / n_e, e2 / n_e
        c0, c1, c2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
        o0, o1, o2 = o0 + k_tilt * c0, o1 + k_tilt * c1, o2 + k_tilt * c2
        gyro_bias[0] = gyro_bias[0] - k_bias * c0 * dt
        gyro_bias[1] = gyro_bias[1] - k_bias * c1 * dt
        gyro_bias[2] = gyro_bias[2] - k_bias * c2 * dt
    rates[0], rates[1], rates[2] = o0, o1, o2
    acc[0] += r00 * m0 + r01 * m1 + r02 * m2
    acc[1] += r10 * m0 + r11 * m1 + r12 * m2
    acc[2] += r20 * m0 + r21 * m1 + r22 * m2
    acc[3] += 1.0
    # integrate_quat: q ⊗ exp(ω dt / 2), exact for a constant rate over dt
    n = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
    angle = n * dt
    if angle < 1e-12:
        return
    s = math.sin(angle / 2) / n
    dw, dx, dy, dz = math.cos(angle / 2), o0 * s, o1 * s, o2 * s
    qw = w * dw - x * dx - y * dy - z * dz
    qx = w * dx + x * dw + y * dz - z * dy
    qy = w * dy - x * dz + y * dw + z * dx
    qz = w * dz + x * dy - y * dx + z * dw
    qn = math.sqrt(qw**2 + qx**2 + qy**2 + qz**2)
    q[0], q[1], q[2], q[3] = qw / qn, qx / qn, qy / qn, qz / qn


@njit(cache=True, inline="always")
def yaw_pull(q, yaw_meas, gain):
    """Rotate ``q`` about world down by ``gain`` times the heading error (in place)."""
    err = wrap_pi(yaw_meas - quat_to_euler(q)[2])
    dq = (math.cos(0.5 * gain * err), 0.0, 0.0, math.sin(0.5 * gain * err))
    q[0], q[1], q[2], q[3] = quat_multiply_t(dq, (q[0], q[1], q[2], q[3]))


@njit(cache=True, inline="always")
def position_predict(x, P, F, B, Q, acc, acc_ned):
    """Kalman prediction with the mean rotated specific force ``acc[:3] / acc[3]`` plus
    gravity as input; resets the sum and writes the kinematic acceleration ``acc_ned``."""
    a = (acc[0] / acc[3], acc[1] / acc[3], acc[2] / acc[3] + G)
    acc[:] = 0.0
    for i in range(3):
        kalman.predict_axis(x, P, F, B, Q, i, a[i])
        acc_ned[i] = a[i] - x[i, 2]


@njit(cache=True)
def position_fuse(x, P, z, mask, r):
    """Fuse the position fix ``z`` on the axes of ``mask`` (variance ``r``); False if no
    axis is selected or a selected component is not finite."""
    return position_fuse_t(x, P, (z[0], z[1], z[2]), (mask[0], mask[1], mask[2]), r)


@njit(cache=True, inline="always")
def position_fuse_t(x, P, z, mask, r):
    """:func:`position_fuse` with ``z`` and ``mask`` as 3-tuples (no allocation)."""
    if not (mask[0] or mask[1] or mask[2]):
        return False
    for axis in range(3):
        if mask[axis] and not math.isfinite(z[axis]):
            return False
    for axis in range(3):
        if mask[axis]:
            kalman.update_position(x, P, axis, z[axis], r)
    return True

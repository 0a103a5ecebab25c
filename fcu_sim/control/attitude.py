"""Quaternion attitude P controller and thrust-vector -> attitude (PX4 ``AttitudeControl``,
``ControlMath::thrustToAttitude``); the same structure as thesis eq. (2.7)'s nonlinear
proportional stabiliser feeding a rate PID.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcu_sim.physics.rotation import cross3, norm3
from fcu_sim.physics.rotation import quat_multiply_t as _qmul
from learnfly.px4 import ParamStore


@njit(cache=True)
def quat_from_two_vectors(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Shortest rotation taking unit vector ``src`` to ``dst``."""
    return np.array(_two_vectors((src[0], src[1], src[2]), (dst[0], dst[1], dst[2])))


@njit(cache=True)
def _two_vectors(s, d):
    """:func:`quat_from_two_vectors` on register tuples (no allocation in the rate loop)."""
    cr = (s[1] * d[2] - s[2] * d[1], s[2] * d[0] - s[0] * d[2], s[0] * d[1] - s[1] * d[0])
    dt = s[0] * d[0] + s[1] * d[1] + s[2] * d[2]
    if math.sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]) < 1e-6 and dt < 0:
        # opposite vectors: rotate 180° about an axis orthogonal to src
        axis = cross3(np.array([s[0], s[1], s[2]]), np.array([1.0, 0.0, 0.0]))
        if norm3(axis) < 1e-6:
            axis = cross3(np.array([s[0], s[1], s[2]]), np.array([0.0, 1.0, 0.0]))
        axis = axis / norm3(axis)
        return (0.0, axis[0], axis[1], axis[2])
    ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
    dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    q = (dt + math.sqrt(ss * dd), cr[0], cr[1], cr[2])
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@njit(cache=True)
def _conj(q):
    return (q[0], -q[1], -q[2], -q[3])


@njit(cache=True)
def _canonical(q):
    return (-q[0], -q[1], -q[2], -q[3]) if q[0] < 0 else q


@njit(cache=True)
def _e_z(q):
    """Third column of the rotation matrix of ``q`` (body z in the world)."""
    w, x, y, z = q
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


@njit(cache=True)
def canonical(q: np.ndarray) -> np.ndarray:
    return -q if q[0] < 0 else q


@njit(cache=True)
def thrust_to_attitude(thr_sp: np.ndarray, yaw_sp: float) -> tuple[np.ndarray, float]:
    """Attitude set-point and collective thrust for a NED thrust vector (PX4 ControlMath).

    Returns ``(q_d, thrust)``, ``thrust = |thr_sp|`` (normalised, along -z_body).
    """
    q_d, norm = thrust_to_attitude_t(thr_sp[0], thr_sp[1], thr_sp[2], yaw_sp)
    return np.array(q_d), norm


@njit(cache=True, inline="always")
def thrust_to_attitude_t(t0, t1, t2, yaw_sp):
    """:func:`thrust_to_attitude` in scalars: ``((w, x, y, z), thrust)``, no allocation."""
    norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    z = (-t0 / norm, -t1 / norm, -t2 / norm) if norm > 1e-6 else (0.0, 0.0, 1.0)
    y_c = (-math.sin(yaw_sp), math.cos(yaw_sp), 0.0)
    x = _cross(y_c, z)
    if z[2] < 0.0:
        x = (-x[0], -x[1], -x[2])
    if abs(z[2]) < 1e-6:
        x = (0.0, 0.0, 1.0)  # vertical thrust impossible: PX4's choice
    n_x = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    x = (x[0] / n_x, x[1] / n_x, x[2] / n_x)
    return _frame_to_quat(x, _cross(z, x), z), norm


@njit(cache=True)
def _cross(a, b):
    """``a × b`` on register tuples (the formula of ``learnfly.geometry.cross3``)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def _frame_to_quat(c0, c1, c2):
    """``learnfly.geometry.dcm_to_quat`` (Shepperd, w >= 0) of the matrix with columns
    ``c0, c1, c2``, on register tuples."""
    r00, r10, r20 = c0
    r01, r11, r21 = c1
    r02, r12, r22 = c2
    tr = r00 + r11 + r22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    return q if q[0] >= 0 else (-q[0], -q[1], -q[2], -q[3])


class AttitudeControl:
    """``update(q, q_d, yawspeed_ff) -> rate set-point`` (FRD, rad/s)."""

    def __init__(self, params: ParamStore):
        self.params = params
        self._version = -1
        self._reload()

    def _reload(self) -> None:
        p = self.params
        self.yaw_w = min(max(p["MC_YAW_WEIGHT"], 0.0), 1.0)
        gain = np.array([p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"]])
        if self.yaw_w > 1e-4:
            gain[2] /= self.yaw_w  # compensate for the yaw-weight rescaling
        self.gain = gain
        self.rate_limit = np.radians(
            [p["MC_ROLLRATE_MAX"], p["MC_PITCHRATE_MAX"], p["MC_YAWRATE_MAX"]]
        )
        self._version = p.version

    def check_params(self) -> None:
        """Reload the gains if a parameter changed."""
        if self._version != self.params.version:
            self._reload()

    def update(self, q: np.ndarray, q_d: np.ndarray, yawspeed_ff: float = math.nan) -> np.ndarray:
        self.check_params()
        return attitude_rate_setpoint(q, q_d, yawspeed_ff, self.gain, self.yaw_w, self.rate_limit)


@njit(cache=True)
def attitude_rate_setpoint(q, q_d, yawspeed_ff, gain, yaw_w, rate_limit):
    """PX4 ``AttitudeControl::update``: reduced attitude first, yaw mixed in with weight
    ``yaw_w``; ``e = 2 imag(canonical(q⁻¹ q_d'))``, ``ω_sp = K ⊙ e`` (+ yaw-rate feed-forward)."""
    out = np.empty(3)
    attitude_rate_setpoint_into(q, q_d, yawspeed_ff, gain, yaw_w, rate_limit, out)
    return out


@njit(cache=True, inline="always")
def attitude_rate_setpoint_into(q, q_d, yawspeed_ff, gain, yaw_w, rate_limit, out):
    """:func:`attitude_rate_setpoint` into ``out`` (no allocation)."""
    qt = (q[0], q[1], q[2], q[3])
    qdt = (q_d[0], q_d[1], q_d[2], q_d[3])
    qd_red = _two_vectors(_e_z(qt), _e_z(qdt))
    if abs(qd_red[1]) > 1 - 1e-5 or abs(qd_red[2]) > 1 - 1e-5:
        qd_red = qdt  # vehicle and thrust exactly opposite
    else:
        qd_red = _qmul(qd_red, qt)  # reduced desired attitude in the world frame
    q_mix = _canonical(_qmul(_conj(qd_red), qdt))
    w = min(max(q_mix[0], -1.0), 1.0)
    z = min(max(q_mix[3], -1.0), 1.0)
    qd = _qmul(qd_red, (math.cos(yaw_w * math.acos(w)), 0.0, 0.0,
                        math.sin(yaw_w * math.asin(z))))
    qe = _canonical(_qmul(_conj(qt), qd))
    for i in range(3):
        out[i] = 2.0 * qe[1 + i] * gain[i]
    if math.isfinite(yawspeed_ff):
        # world z in body (row 2 of R), times the yaw rate
        qw, qx, qy, qz = qt
        row2 = (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy))
        for i in range(3):
            out[i] = out[i] + row2[i] * yawspeed_ff
    for i in range(3):
        if out[i] < -rate_limit[i]:
            out[i] = -rate_limit[i]
        if out[i] > rate_limit[i]:
            out[i] = rate_limit[i]

"""Quaternion attitude P controller and thrust-vector -> attitude (PX4 ``AttitudeControl``,
``ControlMath::thrustToAttitude``); the same structure as thesis eq. (2.7)'s nonlinear
proportional stabiliser feeding a rate PID.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcu_sim.physics.rotation import (
    cross3,
    dcm_to_quat,
    norm3,
)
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
def _qmul(p, q):
    """Hamilton product on register tuples (the formula of ``learnfly.geometry``)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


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
    norm = norm3(thr_sp)
    body_z = -thr_sp / norm if norm > 1e-6 else np.array([0.0, 0.0, 1.0])
    y_c = np.array([-math.sin(yaw_sp), math.cos(yaw_sp), 0.0])
    body_x = cross3(y_c, body_z)
    if body_z[2] < 0.0:
        body_x = -body_x
    if abs(body_z[2]) < 1e-6:
        body_x = np.array([0.0, 0.0, 1.0])  # vertical thrust impossible: PX4's choice
    body_x = body_x / norm3(body_x)
    body_y = cross3(body_z, body_x)
    R = np.empty((3, 3))
    R[:, 0] = body_x
    R[:, 1] = body_y
    R[:, 2] = body_z
    return dcm_to_quat(R), norm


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
    out = np.empty(3)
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
    return out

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
    dot3,
    norm3,
    quat_conjugate,
    quat_multiply,
    quat_to_dcm,
)
from learnfly.px4 import ParamStore


@njit(cache=True)
def quat_from_two_vectors(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Shortest rotation taking unit vector ``src`` to ``dst``."""
    cr = cross3(src, dst)
    dt = src[0] * dst[0] + src[1] * dst[1] + src[2] * dst[2]
    if norm3(cr) < 1e-6 and dt < 0:
        # opposite vectors: rotate 180° about an axis orthogonal to src
        axis = cross3(src, np.array([1.0, 0.0, 0.0]))
        if norm3(axis) < 1e-6:
            axis = cross3(src, np.array([0.0, 1.0, 0.0]))
        axis = axis / norm3(axis)
        return np.array([0.0, axis[0], axis[1], axis[2]])
    q = np.array([dt + math.sqrt(dot3(src, src) * dot3(dst, dst)), cr[0], cr[1], cr[2]])
    return q / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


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
    R = quat_to_dcm(q)
    e_z = R[:, 2].copy()
    e_z_d = quat_to_dcm(q_d)[:, 2].copy()
    qd_red = quat_from_two_vectors(e_z, e_z_d)
    if abs(qd_red[1]) > 1 - 1e-5 or abs(qd_red[2]) > 1 - 1e-5:
        qd_red = q_d.copy()  # vehicle and thrust exactly opposite
    else:
        qd_red = quat_multiply(qd_red, q)  # reduced desired attitude in the world frame
    q_mix = canonical(quat_multiply(quat_conjugate(qd_red), q_d))
    w = min(max(q_mix[0], -1.0), 1.0)
    z = min(max(q_mix[3], -1.0), 1.0)
    qd = quat_multiply(
        qd_red, np.array([math.cos(yaw_w * math.acos(w)), 0.0, 0.0, math.sin(yaw_w * math.asin(z))])
    )
    qe = canonical(quat_multiply(quat_conjugate(q), qd))
    rate_sp = 2.0 * qe[1:] * gain
    if math.isfinite(yawspeed_ff):
        rate_sp = rate_sp + R.T[:, 2] * yawspeed_ff  # world z in body, times the yaw rate
    return np.minimum(np.maximum(rate_sp, -rate_limit), rate_limit)

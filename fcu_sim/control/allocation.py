"""Control allocation for a quadrotor X (PX4 ``control_allocator``, multirotor effectiveness).

Each rotor i contributes force ``CT·axis`` and moment ``CT·(r_i × axis) − CT·KM_i·axis``
with ``axis = (0, 0, −1)``; the pseudo-inverse of the effectiveness matrix is normalised as
in PX4 so that a unit roll/pitch command uses the full motor range, and the collective
column gives each motor the collective thrust. Saturation is resolved by giving up yaw
first, then shifting the collective, then scaling roll/pitch; the saturated directions are
reported back to the rate controller for its anti-windup.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from learnfly.px4 import ParamStore


class QuadXAllocator:
    def __init__(self, rotor_positions: np.ndarray, rotor_spin: np.ndarray, km: float,
                 params: ParamStore):
        self.params = params
        axis = np.array([0.0, 0.0, -1.0])
        B = np.zeros((4, 4))  # rows: roll, pitch, yaw torque, collective thrust (-z)
        for i in range(4):
            r = np.asarray(rotor_positions[i], dtype=float)
            moment = np.cross(r, axis) - rotor_spin[i] * km * axis
            B[0:3, i] = moment
            B[3, i] = 1.0
        mix = np.linalg.pinv(B)  # motors x (roll, pitch, yaw, thrust)
        # PX4 normalisation: roll and pitch share one scale, yaw its own, collective to 1
        rp_scale = max(
            math.sqrt(float(np.sum(mix[:, 0] ** 2)) / 2.0),
            math.sqrt(float(np.sum(mix[:, 1] ** 2)) / 2.0),
        )
        yaw_scale = math.sqrt(float(np.sum(mix[:, 2] ** 2)) / 4.0)
        mix[:, 0:2] /= rp_scale
        mix[:, 2] /= yaw_scale
        mix[:, 3] /= mix[:, 3].max()
        self.mix = mix
        self.saturation_positive = np.zeros(3, dtype=bool)
        self.saturation_negative = np.zeros(3, dtype=bool)

    def allocate(self, torque: np.ndarray, thrust: float) -> np.ndarray:
        """Normalised motor thrusts (0..1) for normalised torques and collective thrust."""
        return allocate_with_priorities(self.mix, torque, thrust, self.saturation_positive,
                                        self.saturation_negative)

    def motor_outputs(self, thrusts: np.ndarray) -> np.ndarray:
        """Motor commands from normalised thrusts through the inverse of ``THR_MDL_FAC``'s
        curve ``f u² + (1 − f) u = T``."""
        return thrust_curve_inverse(np.asarray(thrusts, dtype=float), self.params["THR_MDL_FAC"])


@njit(cache=True)
def thrust_curve_inverse(thrusts, f):
    """Motor commands ``u`` with ``f u² + (1 − f) u = T`` (linear for ``f`` ~ 0)."""
    out = np.empty_like(thrusts)
    thrust_curve_inverse_into(thrusts, f, out)
    return out


@njit(cache=True, inline="always")
def thrust_curve_inverse_into(thrusts, f, out):
    """:func:`thrust_curve_inverse` into ``out`` (may be ``thrusts``)."""
    if f < 1e-6:
        for i in range(thrusts.shape[0]):
            out[i] = thrusts[i]
        return
    b = 1.0 - f
    for i in range(thrusts.shape[0]):
        out[i] = (-b + np.sqrt(b * b + 4.0 * f * thrusts[i])) / (2.0 * f)


@njit(cache=True)
def allocate_with_priorities(mix, torque, thrust, sat_pos, sat_neg):
    """Mix, then desaturate: yaw first, then the collective, then roll/pitch scaled."""
    u = np.empty(4)
    allocate_into(mix, torque, thrust, sat_pos, sat_neg, u)
    return u


@njit(cache=True, inline="always")
def allocate_into(mix, torque, thrust, sat_pos, sat_neg, u):
    """:func:`allocate_with_priorities` into ``u`` (4), element by element (no allocation)."""
    base = (_mix_base(mix, torque, thrust, 0), _mix_base(mix, torque, thrust, 1),
            _mix_base(mix, torque, thrust, 2), _mix_base(mix, torque, thrust, 3))
    yaw = (mix[0, 2] * torque[2], mix[1, 2] * torque[2], mix[2, 2] * torque[2],
           mix[3, 2] * torque[2])
    sat_pos[:] = False
    sat_neg[:] = False
    for i in range(4):
        u[i] = base[i] + yaw[i]
    if _amax(u) > 1.0 or _amin(u) < 0.0:
        # 1) give up yaw as far as needed
        k = 1.0
        for i in range(4):
            if yaw[i] > 0 and base[i] + yaw[i] > 1.0:
                k = min(k, max(0.0, (1.0 - base[i]) / yaw[i]))
            elif yaw[i] < 0 and base[i] + yaw[i] < 0.0:
                k = min(k, max(0.0, -base[i] / yaw[i]))
        if k < 1.0:
            sat_pos[2] = torque[2] > 0
            sat_neg[2] = torque[2] <= 0
        for i in range(4):
            u[i] = base[i] + k * yaw[i]
        # 2) shift the collective
        hi, lo = _amax(u), _amin(u)
        if hi > 1.0 and lo - (hi - 1.0) >= 0.0:
            _shift(u, hi - 1.0)
        elif lo < 0.0 and hi - lo <= 1.0:
            _shift(u, lo)
        # 3) scale roll and pitch about the collective
        if _amax(u) > 1.0 + 1e-9 or _amin(u) < -1e-9:
            center = min(max(thrust, 0.0), 1.0)
            scale = 1.0
            for i in range(4):
                dev = u[i] - center
                if dev > 0:
                    scale = min(scale, (1.0 - center) / dev)
                elif dev < 0:
                    scale = min(scale, center / -dev)
            s = max(scale, 0.0)
            for i in range(4):
                u[i] = center + (u[i] - center) * s
            for a in range(2):
                sat_pos[a] = torque[a] > 0
                sat_neg[a] = torque[a] < 0
    for i in range(4):
        u[i] = min(max(u[i], 0.0), 1.0)  # np.minimum(np.maximum(u, 0), 1), NaN kept


@njit(cache=True)
def _mix_base(mix, torque, thrust, i):
    """Motor ``i``: collective + roll/pitch."""
    return mix[i, 3] * thrust + (mix[i, 0] * torque[0] + mix[i, 1] * torque[1])


@njit(cache=True)
def _shift(u, d):
    for i in range(u.shape[0]):
        u[i] = u[i] - d


@njit(cache=True)
def _amax(u):
    """``u.max()`` as numba computes it (the first NaN wins)."""
    m = u[0]
    for i in range(1, u.shape[0]):
        if math.isnan(m):
            return m
        if math.isnan(u[i]) or u[i] > m:
            m = u[i]
    return m


@njit(cache=True)
def _amin(u):
    """``u.min()`` as numba computes it (the first NaN wins)."""
    m = u[0]
    for i in range(1, u.shape[0]):
        if math.isnan(m):
            return m
        if math.isnan(u[i]) or u[i] < m:
            m = u[i]
    return m

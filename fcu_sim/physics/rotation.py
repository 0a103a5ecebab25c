"""The rotation helpers of :mod:`learnfly.geometry`, compiled with numba for the kernels.

One implementation of the maths (``learnfly.geometry``); this module jits it so that the
physics, estimator and cascade kernels can call it from nopython code. ``integrate_quat``
is physics-only and lives here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from learnfly import geometry as _g

quat_multiply = njit(cache=True)(_g.quat_multiply)
quat_conjugate = njit(cache=True)(_g.quat_conjugate)
quat_to_dcm = njit(cache=True)(_g.quat_to_dcm)
dcm_to_quat = njit(cache=True)(_g.dcm_to_quat)
euler_to_quat = njit(cache=True)(_g.euler_to_quat)
quat_to_euler = njit(cache=True)(_g.quat_to_euler)
wrap_pi = njit(cache=True)(_g.wrap_pi)
cross3 = njit(cache=True)(_g.cross3)
norm3 = njit(cache=True)(_g.norm3)


@njit(cache=True)
def integrate_quat(q: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """``q ⊗ exp(ω dt / 2)``: exact for a constant body rate over ``dt``."""
    n = norm3(omega)
    angle = n * dt
    if angle < 1e-12:
        return q.copy()
    s = math.sin(angle / 2) / n
    dq = np.array([math.cos(angle / 2), omega[0] * s, omega[1] * s, omega[2] * s])
    qn = quat_multiply(q, dq)
    return qn / math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)


@njit(cache=True)
def quat_to_dcm_t(q):
    """:func:`quat_to_dcm` as three row tuples (no allocation)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


@njit(cache=True)
def quat_multiply_t(p, q):
    """:func:`quat_multiply` on register tuples (no allocation)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


@njit(cache=True)
def dot3(a: np.ndarray, b: np.ndarray) -> float:
    """``a · b`` of 3-vectors (in registers: no BLAS call from nopython code)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def mat_vec3(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` for a 3x3 ``R``."""
    return np.array([R[0, 0] * v[0] + R[0, 1] * v[1] + R[0, 2] * v[2],
                     R[1, 0] * v[0] + R[1, 1] * v[1] + R[1, 2] * v[2],
                     R[2, 0] * v[0] + R[2, 1] * v[1] + R[2, 2] * v[2]])


@njit(cache=True)
def mat_t_vec3(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Rᵀ v`` for a 3x3 ``R``."""
    return np.array([R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2],
                     R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2],
                     R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2]])

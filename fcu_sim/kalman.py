"""Position / velocity / accelerometer-bias Kalman filter, one 3-state filter per NED axis.

State per axis ``[p, v, b]`` with the rotated specific force ``a`` as input:

.. math::

    x_{k+1} = F x_k + B a_k,\\quad F = \\begin{bmatrix}1 & dt & -dt^2/2\\\\ 0 & 1 & -dt\\\\
    0 & 0 & 1\\end{bmatrix},\\quad B = [dt^2/2,\\ dt,\\ 0]^T

and position fixes ``z = p + ν``. The 9-state filter of the three axes is block-diagonal,
so three 3-state filters give exactly the same numbers (``tests/fcu_sim/test_kalman.py``
checks this against filterpy's ``KalmanFilter`` on the 9-state model to 1e-12) at a
fraction of the cost: it runs at 100 Hz inside the 1 kHz simulation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fcu_sim.blas_order import gemm_dot3, gemv_dot3


def transition(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F, B)`` of one axis for the step ``dt``."""
    F = np.array([[1.0, dt, -0.5 * dt * dt], [0.0, 1.0, -dt], [0.0, 0.0, 1.0]])
    B = np.array([0.5 * dt * dt, dt, 0.0])
    return F, B


def process_noise(dt: float, accel_noise: float, bias_walk: float) -> np.ndarray:
    """Diagonal ``Q`` of one axis: white acceleration noise and a bias random walk."""
    q_v = accel_noise**2 * dt
    return np.diag([0.25 * q_v * dt * dt, q_v, bias_walk**2 * dt])


@njit(cache=True)
def predict(x, P, F, B, Q, a):
    """x = F x + B a ; P = F P Fᵀ + Q, for each axis (rows of ``x``, slabs of ``P``)."""
    for i in range(3):
        predict_axis(x, P, F, B, Q, i, a[i])


@njit(cache=True, inline="always")
def predict_axis(x, P, F, B, Q, i, a):
    """:func:`predict` for axis ``i`` with the input ``a``, in scalars (no allocation); the
    products are summed as the BLAS sums ``F @ x`` and ``F @ P @ F.T``
    (:mod:`fcu_sim.blas_order`)."""
    xi, Pi = x[i], P[i]
    y0 = gemv_dot3(F[0, 0], F[0, 1], F[0, 2], xi[0], xi[1], xi[2]) + B[0] * a
    y1 = gemv_dot3(F[1, 0], F[1, 1], F[1, 2], xi[0], xi[1], xi[2]) + B[1] * a
    y2 = gemv_dot3(F[2, 0], F[2, 1], F[2, 2], xi[0], xi[1], xi[2]) + B[2] * a
    xi[0], xi[1], xi[2] = y0, y1, y2
    T = (_row_times(F, 0, Pi), _row_times(F, 1, Pi), _row_times(F, 2, Pi))  # F P
    for j in range(3):
        t = T[j]
        for k in range(3):
            Pi[j, k] = gemm_dot3(t[0], t[1], t[2], F[k, 0], F[k, 1], F[k, 2]) + Q[j, k]


@njit(cache=True)
def _row_times(F, j, M):
    """Row ``j`` of ``F @ M`` (3x3) as a tuple."""
    return (gemm_dot3(F[j, 0], F[j, 1], F[j, 2], M[0, 0], M[1, 0], M[2, 0]),
            gemm_dot3(F[j, 0], F[j, 1], F[j, 2], M[0, 1], M[1, 1], M[2, 1]),
            gemm_dot3(F[j, 0], F[j, 1], F[j, 2], M[0, 2], M[1, 2], M[2, 2]))


@njit(cache=True, inline="always")
def update_position(x, P, axis, z, r):
    """Scalar position fix on one axis: H = [1, 0, 0], Joseph-free standard form; in
    scalars, operation for operation the NumPy form ``K = P Hᵀ / S``, ``x += K (z - H x)``,
    ``P = sym((I - K H) P)``."""
    Pi, xi = P[axis], x[axis]
    s = Pi[0, 0] + r  # S = H P Hᵀ + R
    k = (Pi[0, 0] / s, Pi[1, 0] / s, Pi[2, 0] / s)  # K = P Hᵀ S⁻¹
    innovation = z - xi[0]
    for j in range(3):
        xi[j] = xi[j] + k[j] * innovation  # x = x + K (z - H x)
    p0 = (Pi[0, 0], Pi[0, 1], Pi[0, 2])
    m = (_minus_outer_row(Pi, 0, k[0], p0), _minus_outer_row(Pi, 1, k[1], p0),
         _minus_outer_row(Pi, 2, k[2], p0))  # (I - K H) P
    for j in range(3):
        for c in range(3):
            Pi[j, c] = 0.5 * (m[j][c] + m[c][j])  # keep it symmetric


@njit(cache=True)
def _minus_outer_row(Pi, j, k_j, p0):
    """Row ``j`` of ``P - outer(K, P[0])``."""
    return (Pi[j, 0] - k_j * p0[0], Pi[j, 1] - k_j * p0[1], Pi[j, 2] - k_j * p0[2])

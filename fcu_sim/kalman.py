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
        x[i] = F @ x[i] + B * a[i]
        P[i] = F @ P[i] @ F.T + Q


@njit(cache=True)
def update_position(x, P, axis, z, r):
    """Scalar position fix on one axis: H = [1, 0, 0], Joseph-free standard form."""
    Pi = P[axis]
    s = Pi[0, 0] + r  # S = H P Hᵀ + R
    k = Pi[:, 0] / s  # K = P Hᵀ S⁻¹
    x[axis] = x[axis] + k * (z - x[axis, 0])  # x = x + K (z - H x)
    Pi = Pi - np.outer(k, Pi[0, :])  # P = (I - K H) P
    P[axis] = 0.5 * (Pi + Pi.T)  # keep it symmetric

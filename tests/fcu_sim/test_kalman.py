"""The per-axis Kalman filter equals filterpy's KalmanFilter on the 9-state model."""

import numpy as np
from filterpy.kalman import KalmanFilter

from fcu_sim import kalman


def test_per_axis_filter_matches_filterpy_9_state():
    rng = np.random.default_rng(42)
    dt = 0.01
    F1, B1 = kalman.transition(dt)
    Q1 = kalman.process_noise(dt, 0.35, 1e-3)
    P0 = np.diag([1.0, 0.25, 0.01])
    # filterpy, state ordered [p(3), v(3), b(3)]
    ref = KalmanFilter(dim_x=9, dim_z=3, dim_u=3)
    perm = [0, 3, 6, 1, 4, 7, 2, 5, 8]  # axis-major -> quantity-major
    ref.F = np.kron(np.eye(3), F1)[np.ix_(perm, perm)]
    ref.B = np.kron(np.eye(3), B1.reshape(3, 1))[perm, :]
    ref.Q = np.kron(np.eye(3), Q1)[np.ix_(perm, perm)]
    ref.P = np.kron(np.eye(3), P0)[np.ix_(perm, perm)]
    ref.x = np.zeros((9, 1))
    ref.H = np.hstack([np.eye(3), np.zeros((3, 6))])
    x = np.zeros((3, 3))
    P = np.zeros((3, 3, 3))
    P[:] = P0
    r = 0.01**2
    for k in range(500):
        a = rng.normal(size=3)
        ref.predict(u=a.reshape(3, 1))
        kalman.predict(x, P, F1, B1, Q1, a)
        if k % 2 == 0:
            z = rng.normal(size=3)
            ref.update(z.reshape(3, 1), R=np.eye(3) * r)
            for axis in range(3):
                kalman.update_position(x, P, axis, z[axis], r)
    np.testing.assert_allclose(x.T.ravel(), ref.x.ravel(), rtol=0, atol=1e-12)
    P_full = np.zeros((9, 9))
    for axis in range(3):
        idx = [axis, 3 + axis, 6 + axis]
        P_full[np.ix_(idx, idx)] = P[axis]
    np.testing.assert_allclose(P_full, ref.P, rtol=0, atol=1e-12)

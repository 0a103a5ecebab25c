"""RTS smoother of the random-walk disturbance vs batch least squares and filterpy."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from numpy.testing import assert_allclose

from gcs.learning.smoother import rts_random_walk, smoother_operator

P0, Q, R = 0.1, 0.1, 0.01  # Table 9.1, "Proposed"


def _batch_map(r, P0, Q, R, d0):
    """MAP estimate of d(1..N) from the same Gaussian model, as one least-squares problem.

    minimise (d1 - d0)^2 / P0 + sum (d_{k+1} - d_k)^2 / Q + sum (r_k - d_k)^2 / R
    """
    N = len(r)
    rows, rhs = [], []
    e = np.zeros(N)
    e[0] = 1.0
    rows.append(e / np.sqrt(P0))
    rhs.append(d0 / np.sqrt(P0))
    for k in range(N - 1):
        row = np.zeros(N)
        row[k], row[k + 1] = -1.0, 1.0
        rows.append(row / np.sqrt(Q))
        rhs.append(0.0)
    A = np.vstack([np.array(rows), np.eye(N) / np.sqrt(R)])
    b = np.concatenate([rhs, r / np.sqrt(R)])
    d, *_ = np.linalg.lstsq(A, b, rcond=None)
    cov = np.linalg.inv(A.T @ A)
    return d, np.diag(cov)


@pytest.mark.parametrize(("p0", "q", "rr"), [(P0, Q, R), (1.0, 1e-4, 0.04)])
def test_rts_equals_batch_least_squares(p0, q, rr):
    rng = np.random.default_rng(3)
    N = 120
    t = 0.01 * np.arange(1, N + 1)
    r = 0.5 * np.sin(t) ** 2 + 0.1 * rng.standard_normal(N)
    res = rts_random_walk(r, p0, q, rr, d0=0.2)
    d_ls, var_ls = _batch_map(r, p0, q, rr, 0.2)
    # two exact solutions of the same Gaussian problem: agreement to rounding
    assert_allclose(res.d_hat, d_ls, atol=1e-10)
    assert_allclose(res.P_smooth, var_ls, rtol=1e-8)


def test_rts_equals_filterpy_on_the_residual():
    rng = np.random.default_rng(4)
    N = 200
    r = np.cumsum(0.05 * rng.standard_normal(N)) + 0.1 * rng.standard_normal(N)
    kf = KalmanFilter(dim_x=1, dim_z=1)
    kf.x = np.array([[0.0]])
    kf.P = np.array([[P0]])
    kf.F = np.array([[1.0]])
    kf.H = np.array([[1.0]])
    kf.Q = np.array([[Q]])
    kf.R = np.array([[R]])
    mu, cov, _, _ = kf.batch_filter(r)  # predicts before the first update: P0 + Q
    xs, Ps, _, _ = kf.rts_smoother(mu, cov)
    ours = rts_random_walk(r, P0, Q, R, 0.0, first_prior="P0+Q")
    assert_allclose(ours.d_post, mu[:, 0, 0], atol=1e-12)
    assert_allclose(ours.d_hat, xs[:, 0, 0], atol=1e-12)
    assert_allclose(ours.P_smooth, Ps[:, 0, 0], atol=1e-14)


def test_operator_form_equals_recursion_columnwise():
    rng = np.random.default_rng(5)
    N = 90
    r = rng.standard_normal((N, 2))
    S, s0 = smoother_operator(N, P0, Q, R)
    d0 = np.array([0.3, -0.1])
    rec = rts_random_walk(r, P0, Q, R, d0).d_hat
    assert_allclose(S @ r + np.outer(s0, d0), rec, atol=1e-12)
    assert_allclose(rts_random_walk(r[:, 1], P0, Q, R, -0.1).d_hat, rec[:, 1], atol=1e-14)


def test_printed_form_ignores_last_sample_and_lags():
    rng = np.random.default_rng(6)
    r = rng.standard_normal(50)
    a = rts_random_walk(r, P0, Q, R, form="printed").d_hat
    r2 = r.copy()
    r2[-1] += 10.0
    b = rts_random_walk(r2, P0, Q, R, form="printed").d_hat
    assert_allclose(a, b)  # Algorithm 3 as printed never uses y(N)
    # on a ramp the printed form lags the textbook one by about one sample
    ramp = np.arange(50, dtype=float)
    tb = rts_random_walk(ramp, P0, Q, R, form="textbook").d_hat
    pr = rts_random_walk(ramp, P0, Q, R, form="printed").d_hat
    assert np.median(tb[5:-5] - pr[5:-5]) == pytest.approx(1.0, abs=0.15)


@pytest.mark.parametrize("form, d0", [("textbook", "zero"), ("printed", "first_residual")])
def test_silc_estimate_is_the_smoother_operator(form, d0):
    """S-ILC runs the O(N) recursion on both axes; it equals the linear map d = S r + s0 d0
    (which costs O(N^2) to build: 1.7 s at N = 3,200) to rounding, and stores no N x N."""
    from gcs.learning import SILCParams, SmootherILC, lift_continuous

    N = 150
    model = lift_continuous(([1.0], [1.0, 1.0]), 0.05, N, n_axes=2)
    p = SILCParams(form=form, d0=d0)
    ilc = SmootherILC(model, p)
    rng = np.random.default_rng(2)
    U, Y = rng.standard_normal((N, 2)), rng.standard_normal((N, 2))
    S, s0 = smoother_operator(N, p.P0, p.Q, p.R, form=form)
    r = Y - model.apply(U)
    d_0 = r[0] if d0 == "first_residual" else np.zeros(2)
    np.testing.assert_allclose(ilc.estimate(U, Y), S @ r + np.outer(s0, d_0), atol=1e-12)
    assert not any(isinstance(v, np.ndarray) and v.size >= N * N for v in vars(ilc).values())

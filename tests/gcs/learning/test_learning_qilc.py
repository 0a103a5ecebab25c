"""Q-ILC update eq. (9.6): closed form vs least squares; constrained solvers vs each other."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gcs.learning.qilc import AccelBounds, QILCUpdater, QILCWeights, second_difference


def _problem(N=120, seed=7):
    rng = np.random.default_rng(seed)
    t = 0.05 * np.arange(1, N + 1)
    h = 0.05 * np.exp(-t) * np.cos(2 * t)  # a damped pulse response
    F = np.array([[h[i - k] if i >= k else 0.0 for k in range(N)] for i in range(N)])
    target = np.sin(np.pi * t) + 0.05 * rng.standard_normal(N)  # Y_d - D_hat
    U_j = np.sin(np.pi * t)
    return F, U_j, target


def test_unconstrained_update_is_the_least_squares_optimum():
    F, U_j, target = _problem()
    w = QILCWeights(W_e=1.0, W_du=0.01, W_u=0.002)
    upd = QILCUpdater(F, 0.05, w)
    U = upd.solve(U_j, target).U
    # independent: stacked least squares  [F; sqrt(W_u) I; sqrt(W_du) I] U = [b; 0; sqrt(W_du) U_j]
    N = len(U_j)
    A = np.vstack([F, np.sqrt(w.W_u) * np.eye(N), np.sqrt(w.W_du) * np.eye(N)])
    b = np.concatenate([target, np.zeros(N), np.sqrt(w.W_du) * U_j])
    U_ls, *_ = np.linalg.lstsq(A, b, rcond=None)
    assert_allclose(U, U_ls, rtol=1e-8, atol=1e-10)
    # eq. (8.34)-(8.35) with W_u = 0: U = Q_opt U_j + L_opt E_j form of the same optimum
    upd0 = QILCUpdater(F, 0.05, QILCWeights())
    M = F.T @ F + 0.01 * np.eye(N)
    U_8 = np.linalg.solve(M, F.T @ target + 0.01 * U_j)
    assert_allclose(upd0.unconstrained(U_j, target), U_8, rtol=1e-9, atol=1e-10)


def test_second_difference_is_eq_9_9():
    Z = second_difference(5, 0.1)
    assert_allclose(Z[0], [100, -200, 100, 0, 0])
    assert_allclose(Z @ (np.arange(5) * 0.1) ** 2, 2.0 * np.ones(3))


@pytest.fixture(scope="module")
def constrained():
    F, U_j, target = _problem()
    free = QILCUpdater(F, 0.05).unconstrained(U_j, target)
    acc = second_difference(len(U_j), 0.05) @ free
    bounds = AccelBounds(low=0.5 * acc.min(), high=0.5 * acc.max())  # surely active
    return F, U_j, target, bounds


@pytest.mark.parametrize("solver", ["active_set", "cvxpy", "osqp"])
def test_constraints_met_after_scaling(constrained, solver):
    F, U_j, target, bounds = constrained
    upd = QILCUpdater(F, 0.05, bounds=bounds, solver=solver)
    res = upd.solve(U_j, target)
    assert res.active
    assert res.max_violation <= 1e-6  # relative to the bound (scaled rows)
    acc = second_difference(len(U_j), 0.05) @ res.U
    scale = max(abs(bounds.low), abs(bounds.high))
    assert np.all(acc <= bounds.high + 1e-6 * scale)
    assert np.all(acc >= bounds.low - 1e-6 * scale)


def test_active_set_matches_clarabel_and_kkt(constrained):
    F, U_j, target, bounds = constrained
    a = QILCUpdater(F, 0.05, bounds=bounds, solver="active_set")
    c = QILCUpdater(F, 0.05, bounds=bounds, solver="cvxpy")
    ra, rc = a.solve(U_j, target), c.solve(U_j, target)
    assert ra.solver == "active_set"
    # same convex QP, two methods; interior-point accuracy limits the agreement
    assert a.cost(ra.U, U_j, target) <= c.cost(rc.U, U_j, target) * (1 + 1e-7)
    assert_allclose(ra.U, rc.U, atol=1e-5 * np.max(np.abs(rc.U)))


def test_inactive_bounds_return_the_closed_form():
    F, U_j, target = _problem()
    upd = QILCUpdater(F, 0.05, bounds=AccelBounds(-1e6, 1e6))
    res = upd.solve(U_j, target)
    assert (res.active, res.solver) == (False, "closed_form")
    assert_allclose(res.U, upd.unconstrained(U_j, target))


def test_interior_point_on_a_heavily_constrained_problem():
    F, U_j, target = _problem()
    free = QILCUpdater(F, 0.05).unconstrained(U_j, target)
    acc = second_difference(len(U_j), 0.05) @ free
    bounds = AccelBounds(low=0.05 * acc.min(), high=0.05 * acc.max())  # most rows active
    upd = QILCUpdater(F, 0.05, bounds=bounds)
    U0 = upd.unconstrained(U_j, target)
    ipm = upd._ipm(U0, upd.rhs(U_j, target))
    ref = QILCUpdater(F, 0.05, bounds=bounds, solver="cvxpy").solve(U_j, target)
    assert ipm.max_violation <= 1e-6
    assert upd.cost(ipm.U, U_j, target) <= upd.cost(ref.U, U_j, target) * (1 + 1e-7)
    # the public path (active set, falling back to the interior point) gives the same optimum
    res = upd.solve(U_j, target)
    assert_allclose(res.U, ipm.U, atol=1e-6 * np.max(np.abs(ipm.U)))

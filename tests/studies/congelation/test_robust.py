"""studies.congelation.robust: eq. (3.27), Lemma 1, Lemma 2 (eq. 4.33), eq. (3.46)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar

from studies.congelation.robust import (
    ALPHA_STAR,
    X_STAR,
    abs_elementwise,
    plus,
    sigma_modification,
    tanh_bound_lhs,
    tanh_robust_term,
)


@pytest.fixture
def rng():
    return np.random.default_rng(4242)


def test_alpha_star_against_independent_maximisation():
    # x* solves exp(-2x) + 1 - 2x = 0 and maximises x (1 - tanh x); alpha* < 1/e
    assert_allclose(np.exp(-2 * X_STAR) + 1 - 2 * X_STAR, 0.0, atol=1e-12)
    res = minimize_scalar(lambda x: -x * (1 - np.tanh(x)), bounds=(0, 5), method="bounded",
                          options={"xatol": 1e-10})
    assert_allclose(X_STAR, res.x, atol=1e-5)  # bounded Brent's tolerance
    assert_allclose(ALPHA_STAR, -res.fun, rtol=1e-9)
    assert ALPHA_STAR < 1.0 / np.e
    assert_allclose(ALPHA_STAR, 0.2785, atol=5e-5)


def test_inequality_3_27_on_grid():
    """0 <= |x| (1 - tanh|x/y|) <= alpha* |y| on a 401 x 400 grid (y != 0)."""
    x = np.linspace(-50.0, 50.0, 401)
    y = np.concatenate([-np.logspace(-4, 2, 200), np.logspace(-4, 2, 200)])
    X, Y = np.meshgrid(x, y)
    lhs = tanh_bound_lhs(X, Y)
    assert np.all(lhs >= 0.0)
    assert np.all(lhs <= ALPHA_STAR * np.abs(Y) * (1 + 1e-12))
    assert np.all(lhs <= np.abs(Y) / np.e)  # the bound used in eq. (3.28)
    # tight: the maximum over x for y = 1 is alpha*
    assert_allclose(tanh_bound_lhs(X_STAR, 1.0), ALPHA_STAR, rtol=1e-14)


def test_tanh_robust_term():
    assert_allclose(tanh_robust_term([-1.0, 0.0, 2.0], 10.0), np.tanh([-10.0, 0.0, 20.0]))
    with pytest.raises(ValueError, match="lam"):
        tanh_robust_term(1.0, 0.0)


def test_lemma_1_random_matrices(rng):
    """|AB| <= |A||B| element-wise, and Theorem 1's norm consequences; N = 500 draws."""
    for _ in range(500):
        m, k, n = rng.integers(1, 6, size=3)
        A = rng.normal(size=(m, k)) * rng.uniform(0.1, 10)
        B = rng.normal(size=(k, n))
        lhs = abs_elementwise(A @ B)
        rhs = abs_elementwise(A) @ abs_elementwise(B)
        assert np.all(lhs <= rhs + 1e-12)
        for o in ("fro", 1, np.inf):
            assert np.linalg.norm(lhs, o) <= np.linalg.norm(rhs, o) + 1e-12


def test_lemma_2_random_matrices(rng):
    """|A| <= A+ = (A^2 + 1) / 2 element-wise (eq. 4.33), equality at |a| = 1."""
    for _ in range(500):
        A = rng.normal(size=tuple(rng.integers(1, 6, size=2))) * rng.uniform(0.01, 10)
        assert np.all(abs_elementwise(A) <= plus(A))
    assert_allclose(plus([[1.0, -1.0]]), [[1.0, 1.0]])


def test_sigma_modification_eq_3_46():
    assert_allclose(sigma_modification(2.0, 0.5, 100.0, 0.1), [100 * 0.5 - 0.1 * 2.0])
    G = np.diag([1.0, 2.0])
    assert_allclose(sigma_modification([1.0, 1.0], [1.0, 1.0], G, 0.5), [0.5, 1.5])

"""fcc.adaptive.projection: eq. (3.37) ball projection and the eq. (2.21) box projection."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from fcc.adaptive import ProjectionCase, projection_case, rectangular_projection, smooth_projection

EPS1, DELTA1 = 16.0, 9.0  # |theta_hat| free below 4, kept below 5


@pytest.fixture
def rng():
    return np.random.default_rng(20261109)


def test_cases_c1_c2_c3_match_eq_3_37_scalar():
    gamma = 100.0
    # C1: inside Omega_l, unmodified gamma * Phi
    assert projection_case(3.0, 2.0, EPS1) is ProjectionCase.C1
    assert_allclose(smooth_projection(3.0, 2.0, EPS1, DELTA1, gamma), [200.0])
    # C2: outside, Phi points inward
    assert projection_case(4.5, -2.0, EPS1) is ProjectionCase.C2
    assert_allclose(smooth_projection(4.5, -2.0, EPS1, DELTA1, gamma), [-200.0])
    # C3: printed formula gamma (Phi - (th^2 - eps1) Phi th / (delta1 th^2) th)
    th, ph = 4.5, 2.0
    expected = gamma * (ph - (th**2 - EPS1) * ph * th / (DELTA1 * th**2) * th)
    assert projection_case(th, ph, EPS1) is ProjectionCase.C3
    assert_allclose(smooth_projection(th, ph, EPS1, DELTA1, gamma), [expected], rtol=1e-14)
    # on the outer boundary the outward rate is exactly zero (eq. 3.40)
    assert_allclose(smooth_projection(5.0, 3.0, EPS1, DELTA1, gamma), [0.0], atol=1e-12)


def test_continuous_across_inner_boundary():
    # locally Lipschitz: no jump between C1 and C3 at ||theta_hat||^2 = eps1
    a = smooth_projection([4.0 - 1e-9], [1.0], EPS1, DELTA1, 10.0)
    b = smooth_projection([4.0 + 1e-9], [1.0], EPS1, DELTA1, 10.0)
    assert_allclose(a, b, atol=1e-7)


def test_gamma_matrix_reduces_to_scalar(rng):
    th = rng.normal(size=6)
    th *= 4.5 / np.linalg.norm(th)
    ph = th + rng.normal(size=6)
    assert_allclose(smooth_projection(th, ph, EPS1, DELTA1, 7.0 * np.eye(6)),
                    smooth_projection(th, ph, EPS1, DELTA1, 7.0), rtol=1e-13)


@pytest.mark.parametrize("gamma_kind", ["scalar", "matrix"])
def test_invariance_adversarial_phi(rng, gamma_kind):
    """eq. (3.38): theta_hat(0) in Omega stays in Omega for an adversarial Phi(t).

    Phi pushes outward along theta_hat plus a seeded random linear term; the field is
    stiff in the transition layer, hence LSODA; its tolerance 1e-10 bounds the violation
    we accept (1e-6 on ||.||^2).
    """
    q = 3
    A = rng.normal(size=(q, q))
    G = 5.0 if gamma_kind == "scalar" else 5.0 * (A @ A.T + np.eye(q))
    W = rng.normal(size=(q, q))

    def Phi(t, th):
        return 20.0 * th / (np.linalg.norm(th) + 1e-9) + 5.0 * np.sin(3.0 * t) * (W @ th)

    th0 = np.array([1.0, -0.5, 0.2])
    sol = solve_ivp(lambda t, th: smooth_projection(th, Phi(t, th), EPS1, DELTA1, G),
                    (0.0, 5.0), th0, method="LSODA", rtol=1e-10, atol=1e-12, max_step=0.01)
    n2 = np.sum(sol.y**2, axis=0)
    assert n2.max() > EPS1  # the projection was actually exercised (C3)
    assert n2.max() <= EPS1 + DELTA1 + 1e-6


def test_outward_component_nonpositive_outside(rng):
    """Outside Omega_theta_hat the projected field never increases ||theta_hat||^2."""
    for _ in range(2000):
        th = rng.normal(size=4)
        th *= rng.uniform(5.0, 8.0) / np.linalg.norm(th)
        ph = 1e3 * rng.normal(size=4)
        assert th @ smooth_projection(th, ph, EPS1, DELTA1, 3.0) <= 1e-9


def test_lyapunov_term_v2_nonpositive(rng):
    """eq. (3.43)-(3.45): (theta_hat - ell)^T (Proj - gamma Phi) <= 0 for ell in Omega_l."""
    for _ in range(2000):
        ell = rng.normal(size=3)
        ell *= rng.uniform(0.0, 4.0) / np.linalg.norm(ell)
        th = rng.normal(size=3)
        th *= rng.uniform(0.0, 5.0) / np.linalg.norm(th)
        ph = rng.normal(size=3) * 10.0
        gamma = 2.0
        v2 = (th - ell) @ (smooth_projection(th, ph, EPS1, DELTA1, gamma) - gamma * ph)
        assert v2 <= 1e-12


def test_rejects_bad_parameters():
    with pytest.raises(ValueError, match="eps1"):
        smooth_projection(1.0, 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="shape"):
        smooth_projection([1.0, 2.0], [1.0], 1.0, 1.0)
    with pytest.raises(ValueError, match="bound"):
        rectangular_projection([1.0], [1.0], bound=[0.0])


def test_rectangular_inside_is_identity_and_face_stops_outward():
    bound = np.array([[1.8], [0.65]])  # the §2.4 bounds of W_x
    W = np.array([[0.5], [-0.1]])
    Y = np.array([[3.0], [-2.0]])
    assert_allclose(rectangular_projection(W, Y, bound), Y)
    # on the face, outward component vanishes, inward passes unchanged
    Wf = np.array([[1.8], [-0.65]])
    assert_allclose(rectangular_projection(Wf, np.array([[3.0], [-2.0]]), bound), 0.0,
                    atol=1e-12)
    assert_allclose(rectangular_projection(Wf, np.array([[-3.0], [2.0]]), bound),
                    [[-3.0], [2.0]])


def test_rectangular_never_exceeds_box(rng):
    """eq. (2.21) with an adversarial Y: every entry stays in its box."""
    lower = np.array([-1.0, 0.0, -0.5, 2.0])
    upper = np.array([1.0, 3.0, 0.5, 2.5])
    V = rng.normal(size=(4, 4))

    def rhs(t, w):
        Y = 200.0 * np.sin(7.0 * t + np.arange(4)) + 20.0 * (V @ w)
        return rectangular_projection(w, Y, lower=lower, upper=upper, eps=0.2)

    w0 = 0.5 * (lower + upper)
    # the field is stiff near the faces (df/dw ~ 12/h): implicit LSODA
    sol = solve_ivp(rhs, (0.0, 3.0), w0, method="LSODA", rtol=1e-9, atol=1e-12,
                    max_step=0.005)
    tol = 1e-6  # solver tolerance
    assert np.all(sol.y <= upper[:, None] + tol)
    assert np.all(sol.y >= lower[:, None] - tol)
    # and the faces were reached (the test exercises the projection)
    assert np.any(sol.y >= upper[:, None] - 1e-2)


def test_rectangular_beyond_face_points_inward(rng):
    for _ in range(500):
        w = rng.uniform(-3.0, 3.0, size=5)
        Y = 100.0 * rng.normal(size=5)
        P = rectangular_projection(w, Y, bound=1.0)
        outside = np.abs(w) > 1.0
        assert np.all(P[outside] * np.sign(w[outside]) <= 0.0)

"""Ch. 4 spacecraft study (eq. 4.1, detumbling, Controllers A/B/C) in reduced form."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from studies.congelation.metrics import error_norms
from studies.congelation.robust import plus
from studies.congelation.spacecraft import (
    J0_THESIS,
    VARIANTS,
    Appendage,
    DetumblingController,
    TrackingController,
    dynamics,
    omega_d,
    regressor,
    simulate,
    skew,
    theta_of,
)
from studies.table_4_1 import run_tracking

INERTIA = VARIANTS["baseline"]


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_regressor_eq_4_16(rng):
    """W(omega, omega_d_dot) theta = S(J omega) omega - J omega_d_dot for random SPD J."""
    for _ in range(50):
        A = rng.normal(size=(3, 3))
        J = A @ A.T + 3 * np.eye(3)
        w, wdd = rng.normal(size=3), rng.normal(size=3)
        assert_allclose(regressor(w, wdd) @ theta_of(J), skew(J @ w) @ w - J @ wdd,
                        rtol=1e-12, atol=1e-12)


def test_inertia_profile_and_derivative():
    assert_allclose(J0_THESIS, J0_THESIS.T)
    for t in np.linspace(0.0, 10.0, 21):
        J, Jd = INERTIA(t)
        assert np.all(np.linalg.eigvalsh(J) > 0)
        h = 1e-6
        fd = (INERTIA(t + h)[0] - INERTIA(t - h)[0]) / (2 * h)
        assert_allclose(Jd, fd, atol=1e-6)  # central difference error ~h^2
    # congealed ell_J = analytic time-average of m(|rho|^2 I - rho rho^T)
    ap: Appendage = INERTIA.appendage
    r0, n, a = np.array(ap.rho0), np.array(ap.n_hat), ap.a
    mean_J1 = ap.m * ((r0 @ r0 + a**2 / 2) * np.eye(3) - np.outer(r0, r0)
                      - a**2 / 2 * np.outer(n, n))
    assert_allclose(INERTIA.ell_J, J0_THESIS + mean_J1, atol=1e-10)


def test_dynamics_eq_4_1_rigid_energy():
    """Rigid (dJ = 0), u = 0: kinetic energy and |J omega| conserved (independent check)."""
    J = J0_THESIS
    w0 = np.array([1.0, -0.5, 0.3])
    from scipy.integrate import solve_ivp
    sol = solve_ivp(lambda t, w: dynamics(J, np.zeros((3, 3)), w, np.zeros(3)), (0, 20), w0,
                    rtol=1e-10, atol=1e-12)
    wT = sol.y[:, -1]
    assert_allclose(wT @ J @ wT, w0 @ J @ w0, rtol=1e-7)
    assert_allclose(np.linalg.norm(J @ wT), np.linalg.norm(J @ w0), rtol=1e-7)


@pytest.fixture(scope="module")
def detumble():
    return simulate(INERTIA, DetumblingController(), 10.0, [20.0, -5.0, 15.0], dt_log=0.002)


def test_detumbling_converges_with_kv_below_remark_18(detumble):
    assert INERTIA.remark18_margin > 0.1  # K_v = 0.1 I violates K_v > -dJ/2 (Remark 18)
    w = np.linalg.norm(detumble.omega, axis=1)
    assert w[0] > 25.0 and w[-1] < 1e-6


def test_lyapunov_eq_4_8_nonincreasing(detumble):
    """V = 1/2 w^T J w + sigma_tilde^2 / (2 gamma_V) along the detumbling run.

    With sigma_hat_dot = gamma w^T w (eq. 4.12) the derivation (4.9)-(4.13) closes only
    with gamma_V = 2 gamma (the printed 1/(2 gamma) leaves +1/2 sigma_tilde |w|^2); we
    check that V, and that the printed weight is indeed not monotone here.
    """
    gamma = 10.0
    r = detumble
    kinetic = 0.5 * np.einsum("ni,nij,nj->n", r.omega, r.J, r.omega)
    s_tilde = INERTIA.sigma - r.xi[:, 0]
    V = kinetic + s_tilde**2 / (2 * (2 * gamma))
    tol = 1e-6 * V[0]  # integration tolerance (rtol 1e-8) on V ~ 6.6e3
    assert np.all(np.diff(V) <= tol)
    # dissipation, eq. (4.13): V(t) + int w^T K_v w dt <= V(0)
    diss = np.concatenate([[0.0], np.cumsum(0.5 * 0.1 * (np.sum(r.omega[1:] ** 2, 1)
                                                           + np.sum(r.omega[:-1] ** 2, 1))
                                            * np.diff(r.t))])
    assert np.all(V + diss <= V[0] + 10 * tol)
    V_printed = kinetic + s_tilde**2 / (2 * gamma)
    assert V_printed[-1] > V_printed[0]


def test_u_rob_eq_4_35_structure():
    c = TrackingController(variant="A", Delta_J_max=INERTIA.Delta_J_max,
                           J_dot_max=INERTIA.J_dot_max)
    w_d, w_d_dot = omega_d(3.0)
    e = np.array([0.01, -0.02, 0.0])
    M = plus(skew(w_d)) @ INERTIA.Delta_J_max + 0.5 * INERTIA.J_dot_max
    expected = -M @ e - np.tanh(10 * e) * (M @ plus(w_d) + INERTIA.Delta_J_max @ plus(w_d_dot))
    assert_allclose(c.u_rob(e, w_d, w_d_dot), expected, rtol=1e-14)
    assert np.all(TrackingController(variant="B").u_rob(e, w_d, w_d_dot) == 0.0)
    with pytest.raises(ValueError, match="variant"):
        TrackingController(variant="D")


@pytest.fixture(scope="module")
def reduced():
    """Reduced Table 4.1 run: 10 s instead of 100 s, rtol 1e-6 (see convergence test)."""
    return run_tracking(INERTIA, 10.0, rtol=1e-6)


def test_reduced_table_4_1(reduced):
    res, skip, full = reduced
    # A best on both norms (the A < C < B order of the thesis is not reproduced for
    # this J1 profile: C < B only for fast/heavy appendages; see docs/congelation.md)
    assert skip["A"].l2_samples < min(skip["B"].l2_samples, skip["C"].l2_samples)
    assert skip["A"].linf < min(skip["B"].linf, skip["C"].linf)
    for r in res.values():
        assert np.all(np.isfinite(r.u))
        assert np.max(np.linalg.norm(r.xi, axis=1)) <= 50.0 + 1e-4  # projection ball
    assert_allclose(full["A"].linf, np.linalg.norm([0.1, 0.1, 0.1]))  # |e(0)|


def test_convergence_of_tolerance():
    c = TrackingController(variant="A", Delta_J_max=INERTIA.Delta_J_max,
                           J_dot_max=INERTIA.J_dot_max)
    n = {}
    for rtol in (1e-6, 1e-9):
        r = simulate(INERTIA, c, 3.0, [0.1, 0.1, 0.1], rtol=rtol, atol=rtol * 1e-2)
        n[rtol] = error_norms(r.t, r.e)
    assert_allclose(n[1e-6].l2_samples, n[1e-9].l2_samples, rtol=1e-4)

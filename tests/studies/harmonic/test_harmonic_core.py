"""HC core (thesis Ch. 5): T-matrix, HTF, laws, A_T, K_LQ, bounds, harmonic analysis."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lsim

from studies.harmonic import analysis, core, htf


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20260510)


def random_lti(rng, n=6, m=2, p=3):
    """Stable random LTI (A, B, C, D)."""
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))


def freq_resp(A, B, C, D, w):
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


def test_t_matrix_equals_frequency_response_in_time_domain(rng):
    """T of eq. (5.14)/(5.17) predicts the steady-state harmonics of a simulated LTI system."""
    A, B, C, D = random_lti(rng)
    w = 2.0
    T = core.t_matrix(freq_resp(A, B, C, D, w))
    U = rng.standard_normal(4)
    period = 2 * np.pi / w
    t = period / 400 * np.arange(40 * 400)
    u = analysis.synthesize(U, t, w)
    _, y, _ = lsim((A, B, C, D), u, t, interp=True)
    last = slice(-10 * 400, None)
    Y = analysis.harmonic_coefficients(y[last], t[last], w)
    # tolerance: transient e^{-30 T_p} ~ 0 and 400 samples/period (FOH-exact lsim)
    assert_allclose(Y, T @ U, rtol=1e-4, atol=1e-4)


def test_t_matrix_interleaved_blocks_are_eq_5_14(rng):
    G = rng.standard_normal((3, 2)) + 1j * rng.standard_normal((3, 2))
    Ti = core.t_matrix(G, layout="interleaved")
    g = G[1, 0]
    assert_allclose(Ti[2:4, 0:2], [[g.real, g.imag], [-g.imag, g.real]])  # eq. (5.14)
    assert_allclose(core.real_to_complex(core.t_matrix(G)), G)


def test_htf_of_lti_reduces_to_t_matrix(rng):
    """With no periodic terms the HTM is blkdiag(G(j n w)) and yields the T-matrix (5.14)."""
    A, B, C, D = random_lti(rng)
    w, K = 1.3, 2
    G = htf.htm({0: A}, {0: B}, {0: C}, {0: D}, w, K)
    for n in range(-K, K + 1):
        assert_allclose(htf.htm_block(G, n, n, K, 3, 2), freq_resp(A, B, C, D, n * w),
                        atol=1e-12)
        assert_allclose(htf.htm_block(G, n, n - 1, K, 3, 2), 0, atol=1e-12) if n > -K else None
    T_htm = htf.t_from_htm(G, K, 3, 2, n_out=1, n_in=1)
    assert_allclose(T_htm, core.t_matrix(freq_resp(A, B, C, D, w)), atol=1e-12)


def mathieu(eps):
    """Damped Mathieu oscillator x'' + 0.4 x' + (1 + eps cos(w t)) x = u, y = x."""
    A0 = np.array([[0, 1], [-1, -0.4]], complex)
    A1 = np.array([[0, 0], [-eps / 2, 0]], complex)  # eq. (5.26), A_1c = [[0,0],[-eps,0]]
    return {0: A0, 1: A1, -1: A1}, {0: np.array([[0], [1]], complex)}, \
        {0: np.array([[1, 0]], complex)}, {0: np.zeros((1, 1), complex)}


def test_htm_truncation_converges_and_matches_simulation():
    """Truncated HTM of an LTP system converges with the order and matches a simulation."""
    w, eps = 1.7, 0.8
    A, B, C, D = mathieu(eps)
    Ts, errs = htf.truncation_convergence(A, B, C, D, w, [1, 2, 3, 4, 6, 8])
    assert all(e1 >= e2 for e1, e2 in zip(errs[:-1], errs[1:], strict=True))
    assert errs[0] > 1e-4 and errs[-2] < 1e-8  # order 1 is not converged, order 6 is
    # time-domain check of the order-8 T-matrix
    period = 2 * np.pi / w
    t = period / 200 * np.arange(160 * 200)  # Floquet multiplier 0.86: 0.86^150 ~ 1e-10
    U = np.array([0.7, -0.4])
    x = np.zeros(2)
    ys = np.empty(t.size)
    dt = t[1] - t[0]

    def f(tk, xk):
        uk = U[0] * np.cos(w * tk) + U[1] * np.sin(w * tk)
        return np.array([xk[1], -0.4 * xk[1] - (1 + eps * np.cos(w * tk)) * xk[0] + uk])

    for k in range(t.size):  # classical RK4
        ys[k] = x[0]
        k1 = f(t[k], x)
        k2 = f(t[k] + dt / 2, x + dt / 2 * k1)
        k3 = f(t[k] + dt / 2, x + dt / 2 * k2)
        k4 = f(t[k] + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    last = slice(-10 * 200, None)
    Y = analysis.harmonic_coefficients(ys[last], t[last], w)
    assert_allclose(Y, Ts[-1] @ U, atol=1e-7)  # RK4, 200 steps/period: error ~1e-9


def test_fourier_coefficients_match_eq_5_26():
    w = 2.0
    Ac, As = np.array([[1.0, 2.0]]), np.array([[0.5, -1.0]])
    F = htf.fourier_coefficients(lambda t: 3.0 + Ac * np.cos(w * t) + As * np.sin(w * t), w, 2)
    assert_allclose(F[1], (Ac - 1j * As) / 2, atol=1e-14)
    assert_allclose(F[-1], (Ac + 1j * As) / 2, atol=1e-14)
    assert_allclose(F[0], 3.0 + 0 * Ac, atol=1e-14)
    assert_allclose(F[2], 0, atol=1e-14)


def test_harmonic_analysis_fft_agrees_and_rejects_fractional_window():
    w = 0.9
    period = 2 * np.pi / w
    t = 3.1 + period / 64 * np.arange(320)
    y = np.column_stack([1.5 * np.cos(w * t) - 0.3 * np.sin(w * t) + 0.2 * np.cos(3 * w * t),
                         0.7 * np.sin(w * t) + 4.0])
    Y = analysis.harmonic_coefficients(y, t, w)
    assert_allclose(Y, [1.5, 0.0, -0.3, 0.7], atol=1e-12)
    assert_allclose(analysis.harmonics_fft(y, t, w), Y, atol=1e-12)
    with pytest.raises(ValueError, match="integer number"):
        analysis.harmonic_coefficients(y[:-10], t[:-10], w)


def test_lq_law_with_q_identity_r_zero_is_deadbeat(rng):
    """Remark 26: Q = I, R = 0 gives Y(1) = 0 for square T and equals eq. (5.32)."""
    T = core.t_matrix(rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3)))
    K = core.lq_gain(T, np.eye(6), np.zeros((6, 6)))
    assert_allclose(K, core.t_matrix_gain(T), atol=1e-10)
    D = rng.standard_normal(6)
    U0 = rng.standard_normal(6)
    Y0 = core.steady_state_model(U0, T, D)
    U1 = core.hc_update(U0, Y0, T, K)
    assert_allclose(core.steady_state_model(U1, T, D), 0, atol=1e-10)
    # non-square: the residual is the part of D orthogonal to range(T) (least squares)
    Tn = core.t_matrix(rng.standard_normal((4, 2)) + 1j * rng.standard_normal((4, 2)))
    Dn = rng.standard_normal(8)
    Kn = core.lq_gain(Tn, np.eye(8), np.zeros((4, 4)))
    Y1 = core.steady_state_model(core.hc_update(np.zeros(4), Dn, Tn, Kn), Tn, Dn)
    assert_allclose(Tn.T @ Y1, 0, atol=1e-10)


def test_a_t_is_idempotent_and_matches_iteration(rng):
    """Eq. (5.47): A_T^2 = A_T (one-step convergence, eq. 5.46) for any Q, R."""
    T = rng.standard_normal((6, 4))
    Q = np.diag(rng.uniform(0.5, 2.0, 6))
    R = np.diag(rng.uniform(0.1, 1.0, 4))
    K = core.lq_gain(T, Q, R)
    A_T = core.a_t_matrix(T, K)
    assert_allclose(A_T @ A_T, A_T, atol=1e-12)
    D, U0 = rng.standard_normal(6), rng.standard_normal(4)
    Y0 = T @ U0 + D
    U1 = core.hc_update(U0, Y0, T, K)
    assert_allclose(A_T @ np.concatenate([Y0, U0]), np.concatenate([T @ U1 + D, U1]),
                    atol=1e-12)
    # eq. (5.48)-(5.49): the steady-state output is K_LQ D = (I + T K) D
    assert_allclose(T @ U1 + D, core.k_lq(T, Q, R) @ D, atol=1e-12)


def test_output_bound_eq_5_50_holds_for_d_in_range_of_t(rng):
    for _ in range(50):
        T = rng.standard_normal((4, 4))
        Q, R = np.eye(4) * rng.uniform(1, 10), np.eye(4) * rng.uniform(0.01, 1)
        D = rng.standard_normal(4)
        Y = core.k_lq(T, Q, R) @ D
        assert np.linalg.norm(Y) <= core.output_bound(T, Q, R) * np.linalg.norm(D) + 1e-12


def test_robustness_bounds_are_upper_bounds(rng):
    """Eq. (5.55) and the submultiplicative bound exceed rho_s(K_hat Delta T); (5.56) implies <1."""
    Q, R = np.eye(6), 4.0 * np.eye(4)
    for _ in range(200):
        T = rng.standard_normal((6, 4))
        dT = 0.3 * rng.standard_normal((6, 4))
        rho = core.robustness_rho(T + dT, dT, Q, R)
        assert rho <= core.submultiplicative_bound(T + dT, dT, Q, R) + 1e-12
        assert rho <= core.robustness_bound(T, dT, Q, R) + 1e-12
        if np.linalg.svd(dT, compute_uv=False)[0] < core.delta_t_radius(T, Q, R):
            assert core.robustness_bound(T, dT, Q, R) < 1.0

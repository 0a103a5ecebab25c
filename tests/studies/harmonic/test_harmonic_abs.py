"""ABS breadboard (thesis Ch. 6): model, T-matrix from the HTM, reduced Table 6.1."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from studies.harmonic import abs_breadboard as ab
from studies.harmonic import abs_sim, core, htf

THESIS_S = np.array([-0.3251, -0.3583, 0.3583])  # Table 6.1, computed positions


def test_analytic_fourier_coefficients_match_fft_of_a_of_t():
    p = ab.AbsParams()
    A, Bu, Bd, _ = ab.ltp_coefficients(p)
    for idx, coeffs in ((0, A), (1, Bu), (2, Bd)):
        F = htf.fourier_coefficients(lambda t, i=idx: ab.ltp_matrices(p, t)[i], p.Omega, 2)
        for n in range(-2, 3):
            assert_allclose(F[n], coeffs.get(n, 0 * F[n]), atol=1e-12)


def test_t_matrix_matches_closed_form_and_truncation_is_exact():
    """Z(t) = cos(Omega t) I, sensors H_s: T = [Re H_s; -Im H_s] (x) static gain."""
    p = ab.AbsParams()
    T, W = ab.t_and_w(p)
    Hs = p.omega_s**2 / (1j * p.Omega + p.omega_s) ** 2
    assert_allclose(T, np.vstack([Hs.real, -Hs.imag]).repeat(2, 0) * np.tile(
        ab.static_gain(p), (2, 1)), atol=1e-12)
    assert_allclose(W, np.vstack([Hs.real, -Hs.imag]).repeat(2, 0) * np.tile(
        ab.d_abs(p), (2, 1)), atol=1e-12)
    assert_allclose(ab.t_and_w(p, order=4)[0], T, atol=1e-12)  # 3x3 blocks (6.54) suffice


def test_simulated_harmonics_match_t_and_w():
    """The time-domain truth and the HTM model agree (FOH discretisation error ~1e-5)."""
    p = ab.AbsParams()
    T, W = ab.t_and_w(p)
    d = ab.unbalance(list(abs_sim.NOMINAL_UNBALANCE))
    assert_allclose(d, [1.5, -6.51])
    res = abs_sim.run_case(abs_sim.AbsCase(n_updates=1))
    assert_allclose(res.Y[0], W @ d, atol=2e-4)  # 400 samples/rev
    assert_allclose(res.Y[1], T @ res.s_actual[1] + W @ d, atol=2e-4)


def test_reduced_table_6_1():
    """Positions within 2% of Table 6.1 and residual loads below the thresholds."""
    res = abs_sim.run_case(abs_sim.AbsCase(n_updates=2))
    assert np.all(np.abs(res.s_computed[0] - THESIS_S) < 0.02 * np.abs(THESIS_S))
    assert_allclose(res.loads[0], [-1.008, -4.340], rtol=0.01)  # iteration 0
    assert np.all(np.abs(res.loads[1:, 0]) < abs_sim.THRESHOLDS[0])
    assert np.all(np.abs(res.loads[1:, 1]) < abs_sim.THRESHOLDS[1])
    # one-step convergence (eq. 5.46): the second update changes nothing
    assert_allclose(res.s_computed[1], res.s_computed[0], atol=2e-4)
    # and the residual equals K_LQ D of eq. (5.48)
    T, W = ab.t_and_w(ab.AbsParams())
    Y_opt = core.k_lq(T, 10 * np.eye(4), np.eye(3)) @ W @ ab.unbalance(
        list(abs_sim.NOMINAL_UNBALANCE))
    assert_allclose(res.Y[2], Y_opt, atol=2e-4)


def test_result_does_not_hinge_on_time_constants():
    ref = abs_sim.run_case(abs_sim.AbsCase(n_updates=1)).s_computed[0]
    for w_a, w_s in ((0.3, 5.0), (5.0, 100.0)):
        p = ab.AbsParams(omega_a=w_a, omega_s=w_s)
        s = abs_sim.run_case(abs_sim.AbsCase(plant=p, design=p, n_updates=1)).s_computed[0]
        assert_allclose(s, ref, atol=5e-4)  # 0.5 mm on 0.35 m


def test_sizing_margin_from_thesis_numbers():
    """Eqs. (6.55)-(6.56): the dS1 facet has 2.3 / 2.2 - 1 = 4.5% margin (thesis: >= 5%)."""
    margin, facets = ab.sizing_margin(ab.AbsParams())
    assert_allclose(margin, 2.3 / 2.2 - 1, rtol=1e-12)
    assert max(f[1] for f in facets) > 1.05


def test_mc_cases_are_seeded():
    a = abs_sim.mc_seed_case((7, 3, "uniform"))
    b = abs_sim.mc_seed_case((7, 3, "uniform"))
    c = abs_sim.mc_seed_case((7, 4, "uniform"))
    assert a == b and a != c
    rows = abs_sim.robustness_chunk((1, 0, 20))
    assert np.all(rows[:, 0] <= rows[:, 2] + 1e-12) and np.all(rows[:, 0] < 0.1)

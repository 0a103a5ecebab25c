"""The reading variants of Tables 4.1 and 6.2 (studies/table_{4_1,6_2}_variants.py)."""

from __future__ import annotations

import numpy as np
import pytest

from studies import table_4_1_variants as t41
from studies import table_6_2_variants as t62
from studies.harmonic import abs_sim


def test_leakage_readings_are_the_printed_update_laws():
    inr = t41.profile("baseline")
    w, xi, t = np.array([0.3, -0.2, 0.5]), np.full(6, 2.0), 1.3  # |xi| < 40: no projection
    Phi = (lambda c: c.derivative(t, w, xi))  # noqa: E731
    B, C, Cg = (t41.controller(v, inr) for v in ("B", "C", "C_gamma"))
    # eq. (3.46) as printed: Gamma W^T e - sigma theta_hat
    assert np.allclose(Phi(C), Phi(B) - 10.0 * xi)
    # leakage inside Gamma: Gamma (W^T e - sigma theta_hat)
    assert np.allclose(Phi(Cg), Phi(B) - 1000.0 * 10.0 * xi)
    assert np.allclose(Phi(t41.controller("P", inr)), 0.0)  # no adaptation


def test_drawn_profiles_are_seeded_and_in_the_family():
    a, b = t41.drawn_profile(3).appendage, t41.drawn_profile(3).appendage
    assert a == b and a != t41.drawn_profile(4).appendage
    for s in range(20):
        ap = t41.drawn_profile(s).appendage
        assert 2 <= ap.m <= 10 and 0.2 <= ap.a <= 1 and 0.5 <= ap.Omega <= 2
        assert 0.5 <= np.linalg.norm(ap.rho0) <= 1.5


def test_short_study_orderings_and_spreads():
    res = t41.study(["draw0", "draw1"], 2.0, 1e-6, 1.0, workers=1)
    for d in res["profiles"].values():
        n = d["norms"]["skip"]
        assert n["A"][0] < min(n["B"][0], n["C"][0])  # A best, as in the thesis
        assert d["theta_final"]["P"] == 0.0
        o = d["orderings"]["C/skip"]
        assert o["l2_A<C<B"] == (n["A"][0] < n["C"][0] < n["B"][0])
    s = res["readings"]["C/skip"]["draw_spread"]["B"]["l2"]
    v = [res["profiles"][p]["norms"]["skip"]["B"][0] for p in ("draw0", "draw1")]
    assert s["mean"] == pytest.approx(np.mean(v)) and s["std"] == pytest.approx(np.std(v, ddof=1))


def test_6_2_readings_share_the_draws():
    d = t62.case(62, 5, "d-uniform")
    f = t62.case(62, 5, "fn3-uniform")
    z = t62.case(62, 5, "no-dist-error")
    assert f.plant == d.plant and f.f_res == d.f_res  # same ABS and disturbance draws
    assert f.unbalance_masses == abs_sim.NOMINAL_UNBALANCE != d.unbalance_masses
    assert z.f_res == (0.0, 0.0) and z.unbalance_masses == d.unbalance_masses


def test_quadrature_floor_against_the_linearised_error():
    # a sin(x + phi) -> sin coefficient a cos(phi); linearised error -dA cos(phi_e) +
    # A_e sin(phi_e) dphi, estimated on an independent stream
    rng = np.random.default_rng(123)
    dA, dp = rng.uniform(-0.05, 0.05, 400_000), rng.uniform(-0.1, 0.1, 400_000)
    lin = np.abs(-dA * np.cos(abs_sim.PHI_E) + abs_sim.A_E * np.sin(abs_sim.PHI_E) * dp).mean()
    assert t62.quadrature_floor("uniform") == pytest.approx(lin, rel=0.02)
    assert t62.quadrature_floor("normal3") < t62.quadrature_floor("uniform")


def test_6_2_small_study_stats():
    res = t62.study(["fn3-uniform", "no-dist-error"], [62, 0], 3, workers=1)
    for rd in ("fn3-uniform", "no-dist-error"):
        per = res["readings"][rd]["per_seed"]
        assert per[62]["runs"] == 3 and 0 <= per[62]["below"] <= 3
        m = res["readings"][rd]["spread"]["Mean"]["mean"][0]
        assert m == pytest.approx((per[62]["Mean"][0] + per[0]["Mean"][0]) / 2)
    # removing the disturbance error removes its quadrature residual from the force
    fz = res["readings"]["no-dist-error"]["per_seed"][62]["quadrature_mean"]
    assert fz == 0.0

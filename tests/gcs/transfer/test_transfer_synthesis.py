"""Transfer-map synthesis: weight, structure, recovery of an exact map, norm verification."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from gcs.transfer import (
    MapStructure,
    Plant,
    SynthesisOptions,
    coefficient_family,
    factor_params,
    makeweight,
    poly_from_factors,
    second_order,
    second_order_family,
    synthesize_map,
    weighted_norm,
)

W = makeweight(40.0, 2.0, 0.99)


def test_makeweight_matches_reproduction_notes():
    num, den = (np.ravel(c) for c in control.tfdata(W))
    # docs/reproduction.md: W(s) = (0.99 s + 0.28222)/(s + 0.0070556), 5 significant digits
    assert_allclose(num, [0.99, 0.28222], rtol=2e-5)
    assert_allclose(den, [1.0, 0.0070556], rtol=2e-5)
    assert_allclose(abs(control.evalfr(W, 2j)), 1.0, rtol=1e-12)  # crossover at 2 rad/s
    with pytest.raises(ValueError, match="opposite sides"):
        makeweight(0.5, 2.0, 0.9)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_factored_polynomials_are_hurwitz_and_invert(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        theta = rng.normal(0.0, 2.0, n)
        p = poly_from_factors(theta, n)
        assert p[-1] == 1.0 and len(p) == n + 1
        assert np.all(np.roots(p).real < 0)
        # the inverse map reproduces the polynomial (theta itself is not unique)
        assert_allclose(poly_from_factors(factor_params(p, n), n), p, rtol=1e-8, atol=1e-12)
    with pytest.raises(ValueError, match="not Hurwitz"):
        factor_params([1.0, -1.0, 1.0], 2)


def test_response_gradient_matches_finite_differences():
    st = MapStructure(3, 3, free_gain=True)
    theta = np.random.default_rng(0).normal(0.0, 1.0, st.n_params)
    s = 1j * np.logspace(-2, 2, 7)
    M, dM = st.response(theta, s)
    num, den = st.polys(theta)
    assert_allclose(M, np.polyval(num, s) / np.polyval(den, s), rtol=1e-12)
    h = 1e-6
    for i in range(st.n_params):
        e = np.zeros(st.n_params)
        e[i] = h
        fd = (st.response(theta + e, s)[0] - st.response(theta - e, s)[0]) / (2 * h)
        assert_allclose(dM[i], fd, rtol=1e-6, atol=1e-9)  # central difference, O(h^2)


def test_recovers_exact_third_order_map():
    # G1 = G2 M_true with M_true in the structure: the optimum is M_true with norm 0
    G2 = second_order(1.0, 0.8)
    num_t = np.array([0.5, 1.2, 1.5, 1.0])
    den_t = np.polymul([0.2, 1.0], [0.1, 0.5, 1.0])
    G1 = Plant(tuple(np.polymul(G2.num, num_t)), tuple(np.polymul(G2.den, den_t)))
    M = synthesize_map(G1, [G2], W, MapStructure(3, 3))
    assert M.norm < 1e-5
    assert_allclose(M.num, num_t, rtol=1e-4)
    assert_allclose(M.den, den_t, rtol=1e-4)


def test_recovers_nominal_map_of_section_10_3():
    # G2^-1 G1 of eqs. (10.8)-(10.9) is exactly in the structure eq. (10.10)
    M = synthesize_map(second_order(4.0, 0.7), [second_order(1.0, 0.8)], W, MapStructure(2, 2))
    assert_allclose(M.num, [1.0, 1.6, 1.0], rtol=1e-5)
    assert_allclose(M.den, [1 / 16, 0.35, 1.0], rtol=1e-5)


@pytest.fixture(scope="module")
def robust_map():
    fam = second_order_family(1.0, 0.8, 0.2, 12, seed=3)
    opt = SynthesisOptions(n_grid=250, starts=3)
    return fam, synthesize_map(second_order(4.0, 0.7), fam, W, MapStructure(2, 2),
                               nominal=second_order(1.0, 0.8), options=opt)


def test_reported_norm_matches_control_norm_and_dense_grid(robust_map):
    fam, M = robust_map
    G1 = second_order(4.0, 0.7)
    Mt = control.tf(list(M.num), list(M.den))
    indep = max(control.norm(W * (G1.tf() - G.tf() * Mt), "inf") for G in fam)
    assert abs(M.norm - indep) <= 0.01 * indep  # acceptance: within 1 %
    w = np.logspace(-4, 3, 40000)  # a second, independent evaluation (dense grid)
    Wj = np.array([control.evalfr(W, 1j * x) for x in w[::400]])  # spot check of W
    assert_allclose(np.abs(Wj), np.abs((0.99j * w[::400] + 0.28222) / (1j * w[::400]
                                                                      + 0.0070556)), rtol=1e-4)
    Wf = (0.99 * 1j * w + W.num[0][0][1]) / (1j * w + W.den[0][0][1])
    grid = max(np.abs(Wf * (G1.freqresp(w) - G.freqresp(w) * M.freqresp(w))).max() for G in fam)
    assert abs(M.norm - grid) <= 0.01 * grid
    assert M.norm >= M.norm_grid * (1 - 1e-6)  # the grid value is a lower bound


def test_robust_map_is_stable_minimum_phase_and_beats_nominal(robust_map):
    fam, M = robust_map
    assert M.is_stable and M.is_minimum_phase
    assert M.num[-1] == 1.0 and M.den[-1] == 1.0  # eq. (10.10) normalisation
    nominal = ((1.0, 1.6, 1.0), (1 / 16, 0.35, 1.0))
    assert M.norm < weighted_norm(nominal, second_order(4.0, 0.7), fam, W).max()


def test_uav_thesis_maps_sit_on_the_dc_floor():
    # with M(0) = 1 the weighted error at w = 0 is 40 |G1(0) - G2(0)| for every map
    G1 = Plant((0.08, 1.94), (1.0, 1.75, 2.01), 0.25)
    G2 = Plant((0.02, 1.97), (1.0, 1.92, 1.94), 0.20)
    floor = 40.0 * abs(G1.dcgain() - G2.dcgain())
    M_1014 = ((0.14, 1.79, 1.79, 1.0), (0.15, 1.66, 1.78, 1.0))
    assert_allclose(weighted_norm(M_1014, G1, [G2], W)[0], floor, rtol=1e-4)
    fam = coefficient_family(G2, 0.15, 0.10, 0, seed=0)  # the 16 corners
    assert len(fam) == 16
    M = synthesize_map(G1, [G2], W, MapStructure(3, 3), options=SynthesisOptions(starts=2))
    assert_allclose(M.norm, floor, rtol=1e-4)
    assert M.is_stable and M.is_minimum_phase

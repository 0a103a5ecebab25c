"""Ch. 3 scalar study (eq. 3.57, Controllers A/B/C) in reduced form."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from studies.congelation.metrics import error_norms, single_sided_spectrum
from studies.congelation.scalar import (
    E_LOG,
    VARIANTS,
    ControllerA,
    ControllerB,
    ControllerC,
    ThetaProfile,
    dynamics,
    reference,
    simulate,
)
from studies.table_3_1 import run_variant

THETA = VARIANTS["baseline"]


def test_theta_profile_matches_section_3_5():
    t = np.arange(0.0, 200.0, 0.001)
    th = THETA(t)
    # time-average ell_theta = 2 (harmonics average out over long windows: loose tol)
    assert_allclose(th.mean(), 2.0, atol=0.05)
    assert np.all(np.abs(th - 2.0) <= THETA.delta_bound + 1e-12)
    # stair: piecewise constant on 0.1 s intervals, jumps at multiples of 0.1 s
    stair = THETA(t) - sum(a * np.sin(w * t + p) for a, w, p in THETA.harmonics)
    k = np.floor(t / 0.1 + 1e-9)
    jumps = np.nonzero(np.abs(np.diff(stair)) > 1e-9)[0]
    assert np.all(np.diff(k)[jumps] == 1)
    assert_allclose(sum(THETA.stair_values), 0.0, atol=1e-12)
    # seeded: same seed same profile, other seed differs
    assert ThetaProfile.from_seed(0) == THETA
    assert ThetaProfile.from_seed(1) != THETA


def test_dynamics_and_reference():
    assert dynamics(2.0, 3.0, -1.0) == 2.0 * 9.0 - 1.0  # eq. (3.57)
    xr, xrd = reference(1.3)
    assert_allclose(xr, math.sin(0.13) + 0.1 * math.sin(1.3))
    h = 1e-6
    assert_allclose(xrd, (reference(1.3 + h)[0] - reference(1.3 - h)[0]) / (2 * h), rtol=1e-8)


def test_controller_a_law_eq_3_55_and_update_3_53():
    c = ControllerA()
    t, x, xi = 0.7, 0.4, np.array([1.5, 2.0])
    xr, xrd = reference(t)
    e = x - xr
    u = (-0.01 * e - 1.5 * x**2 - 2.0 * math.tanh(10 * e) * x**2
         - 2.0 * 2 / (10 * E_LOG) * e + xrd)
    assert_allclose(c.control(t, x, xi), u, rtol=1e-14)
    d = c.derivative(t, x, xi)
    assert_allclose(d[0], 100 * e * x**2, rtol=1e-14)  # C1 of eq. (3.37)
    assert_allclose(d[1], 100 * e * (2 / (10 * E_LOG) * e + x**2 * math.tanh(10 * e)))


def test_controller_c_is_sigma_modification_inside_ball():
    b, c = ControllerB(), ControllerC()
    t, x, xi = 0.3, 0.5, np.array([2.0])
    assert c.control(t, x, xi) == b.control(t, x, xi)
    assert_allclose(c.derivative(t, x, xi), b.derivative(t, x, xi) - 0.1 * 2.0, rtol=1e-13)


@pytest.fixture(scope="module")
def reduced():
    """Reduced Table 3.1 run: 20 s instead of 100 s, rtol 1e-6 (see convergence test)."""
    return run_variant(THETA, 20.0, rtol=1e-6)


def test_reduced_table_ordering(reduced):
    results, norms = reduced
    a, b, c = norms["A"], norms["B"], norms["C"]
    # holds on the 20 s run as on the full 100 s one (docs/congelation.md)
    assert a.l2_samples < c.l2_samples < b.l2_samples
    assert a.linf < min(b.linf, c.linf)
    for r in results.values():
        assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.u))
        # projection keeps theta_hat in Omega_theta_hat: |theta_hat| <= 5 (+ solver tol)
        assert np.max(np.abs(r.xi[:, 0])) <= 5.0 + 1e-5
    # delta_hat is non-decreasing (eq. 3.53: e tanh(lambda e) >= 0)
    assert np.all(np.diff(results["A"].xi[:, 1]) >= -1e-9)


def test_controller_a_input_has_less_high_frequency_content(reduced):
    """Fig. 3.6: A does not excite high frequencies (energy above 2 Hz smaller than B's)."""
    results, _ = reduced
    hf = {}
    for n, r in results.items():
        f, P1 = single_sided_spectrum(r.u, 0.01)
        hf[n] = float(np.sum(P1[f > 2.0] ** 2))
    assert hf["A"] < hf["B"]


def test_convergence_of_tolerance():
    """rtol 1e-6 and 1e-9 agree on the norms to 1e-4 relative: the default 1e-8 is ample."""
    n = {}
    for rtol in (1e-6, 1e-9):
        r = simulate(THETA, ControllerB(), 5.0, rtol=rtol, atol=rtol * 1e-2)
        n[rtol] = error_norms(r.t, r.e)
    assert_allclose(n[1e-6].l2_samples, n[1e-9].l2_samples, rtol=1e-4)
    assert_allclose(n[1e-6].linf, n[1e-9].linf, rtol=1e-4)


def test_error_norm_definitions():
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    e = np.ones_like(t) * 0.5
    n = error_norms(t, e)
    assert_allclose(n.l2_samples, 0.5 * math.sqrt(t.size))
    assert_allclose(n.l2, 0.5 * math.sqrt(10.0))  # continuous L2
    assert_allclose(n.rms, 0.5)
    assert n.linf == 0.5
    # spectrum of a pure sine: amplitude at its frequency
    u = 2.0 * np.sin(2 * np.pi * 1.0 * t[:-1])
    f, P1 = single_sided_spectrum(u, 0.01)
    assert_allclose(P1[np.argmin(np.abs(f - 1.0))], 2.0, rtol=1e-9)

"""MRAC of eqs. (2.14)-(2.22) on the linear design model."""

import numpy as np
import pytest

from fcc.adaptive.linear_model import simulate_axis
from fcc.adaptive.mrac import MracAxis, MracDesign, XyMrac

LEVELS = (0, 1, 2, 1, 0, -1, -2, -1, 0)


def stair(a, hold=5.0):
    return lambda t: a * LEVELS[min(int(t // hold), len(LEVELS) - 1)] if t >= 1.0 else 0.0


def test_lyapunov_solution():
    d = MracDesign()
    P = d.P
    np.testing.assert_allclose(d.A_r.T @ P + P @ d.A_r, -np.eye(2), atol=1e-12)
    # closed form for A_r = [[0,1],[-a,-b]], Q = I (a = wn², b = 2 zeta wn)
    a, b = d.omega_n**2, 2 * d.zeta * d.omega_n
    p22 = (1 + 1 / a) / (2 * b)
    p12 = 1 / (2 * a)
    p11 = b * p12 + a * p22
    np.testing.assert_allclose(P, [[p11, p12], [p12, p22]], rtol=1e-12)


def test_matching_condition():
    d = MracDesign()
    for s in (-1.0, 1.0):
        A = np.array([[0.0, 1.0], [0.0, 0.0]])
        np.testing.assert_allclose(A - np.outer(d.B(s), d.W_ideal(s)), d.A_r, atol=1e-12)
        np.testing.assert_allclose(d.B(s) * d.K_r(s), d.B_r, atol=1e-12)
    # §2.4 bounds just contain the ideal gain (docs/reproduction.md)
    assert np.all(np.abs(d.W_ideal(-1.0)) < np.array(d.bounds))


@pytest.mark.parametrize("hedging", [False, True])
def test_projection_never_exceeds_bounds(hedging):
    rng = np.random.default_rng(7)
    d = MracDesign(gamma=5000.0, hedging=hedging, bounds=(0.3, 0.2), u_max=10.0)
    ax = MracAxis(d, -1.0)
    for _ in range(5000):
        x = rng.normal(scale=3.0, size=2)
        ax.step(0.01, x, float(rng.normal()), float(rng.normal()))
        assert np.all(np.abs(ax.W_x_hat) <= np.array(d.bounds))


def test_standard_mrac_matched_uncertainty_error_to_zero():
    """No actuator dynamics, uncertain A (matched): e = x - x_i -> 0 (Lyapunov, eq. 2.21)."""
    d = MracDesign(gamma=100.0, hedging=False, bounds=(3.0, 1.5), u_max=10.0)
    dA = np.array([0.4, -0.2])  # W_x = W_ideal + dA, still inside the box
    assert np.all(np.abs(d.W_ideal(-1.0) + dA) < np.array(d.bounds))
    r = simulate_axis(d, lambda t: 0.2 * np.sin(0.7 * t) + 0.1 * np.sin(1.9 * t), 80.0,
                      dA=dA, x0=[0.3, 0.0])
    e = np.linalg.norm(r.x - r.x_i, axis=1)
    assert e[: len(e) // 10].max() > 0.05
    assert e[-2500:].max() < 2e-3  # last 10 s: < 1 % of the initial error
    # persistently exciting command: the estimate converges to W_x as well
    np.testing.assert_allclose(r.W_x_hat[-1], d.W_ideal(-1.0) + dA, atol=0.05)


def test_hedging_mrac_error_to_zero_with_actuator_dynamics():
    """With the first-order actuator (M above the LMI bound), hedging keeps e = x - x_r -> 0."""
    d = MracDesign(gamma=300.0, hedging=True, u_max=10.0)
    r = simulate_axis(d, stair(0.05), 41.0, M=5.5)
    e_r = np.abs(r.x[:, 0] - r.x_r[:, 0])
    assert e_r[-1000:].max() < 0.01


def test_hedging_beats_standard_on_linear_model():
    """§2.4 qualitative claim on eq. (2.14) + (2.17): hedging (gamma 300) better than standard
    (gamma 100) on peak and RMS of |x - x_i| for the documented stair."""
    res = {}
    for hed, g in ((True, 300.0), (False, 100.0)):
        d = MracDesign(gamma=g, hedging=hed, u_max=10.0)
        r = simulate_axis(d, stair(0.05), 41.0, M=5.5)
        e = np.abs(r.x[:, 0] - r.x_i[:, 0])
        res[hed] = (e.max(), np.sqrt(np.mean(e**2)))
    assert res[True][0] < res[False][0] and res[True][1] < res[False][1]


def test_standard_mrac_loses_the_hold_for_large_steps():
    """Literal law, M = 5.5: the standard MRAC hold is unstable for large set-points
    (gamma c² beyond ~1.5, docs/reproduction.md) while hedging is not."""
    late = {}
    for hed in (True, False):
        d = MracDesign(gamma=100.0, hedging=hed, u_max=10.0)
        r = simulate_axis(d, lambda t: 0.3 if t > 1 else 0.0, 30.0, M=5.5)
        late[hed] = np.ptp(r.x[-1250:, 0] - r.x_i[-1250:, 0])
    assert late[True] < 0.01 < late[False]


def test_xy_axes_signs_and_status():
    m = XyMrac(MracDesign())
    m.reset([1.0, 2.0])
    u = m.update(0.0, [1.0, 2.0], [0.0, 0.0], [0.0, 0.0], [1.5, 2.5])
    u = m.update(0.01, [1.0, 2.0], [0.0, 0.0], [0.0, 0.0], [1.5, 2.5])
    # North step: pitch nose-down (negative theta); East step: roll right (positive phi)
    assert u[0] < 0 < u[1]
    st = m.status()
    assert set(st["x"]) >= {"W_x_hat", "x_r", "w_minus_u", "e"}


def test_design_rejects_bad_values():
    with pytest.raises(ValueError, match="gamma"):
        MracDesign(gamma=-1.0)
    with pytest.raises(ValueError, match="Q"):
        MracDesign(Q=((1.0, 0.0), (0.0, -1.0)))

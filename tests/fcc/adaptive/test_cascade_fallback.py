"""Ch. 2 cascade (attitude extraction, limits) and the fallback flag of MRAC and L1."""

import math

import numpy as np
import pytest

from fcc.adaptive.cascade import (
    AdaptivePositionController,
    CascadeDesign,
    VehicleState,
    achieved_tilt,
    attitude_extraction,
    dcm_to_quat,
    quat_to_dcm,
)
from fcc.adaptive.l1 import L1Augmentation, L1Design
from fcu_sim.physics.rotation import euler_to_quat, quat_to_euler

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def state(t=0.0, p=(0.0, 0.0, -2.0), v=(0.0, 0.0, 0.0), q=LEVEL, valid=True):
    return VehicleState(t, np.array(p, float), np.array(v, float), np.array(q, float), valid)


def test_quaternion_helpers_match_fcu_sim():
    rng = np.random.default_rng(3)
    for _ in range(50):
        r, p, y = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)
        q = euler_to_quat(r, p, y)  # independent implementation (fcu_sim)
        np.testing.assert_allclose(dcm_to_quat(quat_to_dcm(q)), q * np.sign(q[0]), atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_attitude_extraction_small_tilt_and_yaw(yaw):
    mg = 0.25 * 9.81
    theta_p, phi_p = -0.1, 0.05
    f = np.array([-mg * theta_p, mg * phi_p, -mg])  # eqs. (2.12)-(2.13) in NED
    q, T = attitude_extraction(f, yaw)
    R = quat_to_dcm(q)
    np.testing.assert_allclose(-T * R[:, 2], f, atol=1e-12)  # eq. (2.5): f_d = T R_p (-e3)
    # eq. (2.6): b_p2 is orthogonal to the heading b_p1 = [cos yaw, sin yaw, 0]
    assert R[:, 1] @ np.array([math.cos(yaw), math.sin(yaw), 0.0]) == pytest.approx(0, abs=1e-12)
    assert quat_to_euler(q)[2] == pytest.approx(yaw, abs=5e-3)  # = yaw up to the tilt
    # world-frame tilt of the thrust axis: independent of yaw, inverse of eqs. (2.12)-(2.13)
    np.testing.assert_allclose(achieved_tilt(q), [theta_p, phi_p], atol=1e-12)
    if yaw == 0.0:
        roll, pitch, _ = quat_to_euler(q)
        assert pitch == pytest.approx(math.atan(theta_p), abs=2e-3)
        assert roll == pytest.approx(phi_p, abs=2e-3)


def test_limits_hold():
    ctrl = AdaptivePositionController(CascadeDesign(tilt_max=0.3))
    ctrl.update(0.0, state(), [0.0, 0.0, -2.0])
    for k in range(1, 200):  # a huge set-point: tilt and thrust limited, W bounded
        cmd = ctrl.update(0.004 * k, state(0.004 * k), [50.0, -50.0, -10.0])
        if not cmd.ok:
            break
        R = quat_to_dcm(cmd.q_d)
        assert math.acos(R[2, 2]) <= 0.3 + 1e-9
        assert 0.05 <= cmd.thrust <= 0.9
        for ax in (ctrl.mrac.x, ctrl.mrac.y):
            assert np.all(np.abs(ax.W_x_hat) <= np.array(ax.design.bounds))


def _engaged():
    ctrl = AdaptivePositionController(CascadeDesign())
    assert ctrl.update(0.0, state(), [0.0, 0.0, -2.0]).ok
    assert ctrl.update(0.004, state(0.004), [0.0, 0.0, -2.0]).ok
    return ctrl


def test_mrac_fallback_on_nan():
    ctrl = _engaged()
    cmd = ctrl.update(0.008, state(0.008, p=(math.nan, 0.0, -2.0)), [0.0, 0.0, -2.0])
    assert not cmd.ok and ctrl.fallback and "nan" in cmd.reason
    # latched: a good sample afterwards does not re-engage silently
    assert not ctrl.update(0.012, state(0.012), [0.0, 0.0, -2.0]).ok
    assert ctrl.status()["fallback"] is True


def test_mrac_fallback_on_estimate_loss():
    ctrl = _engaged()
    cmd = ctrl.update(0.008, state(0.008, valid=False), [0.0, 0.0, -2.0])
    assert not cmd.ok and cmd.reason == "estimate lost"
    ctrl = _engaged()
    cmd = ctrl.update(1.0, state(0.004), [0.0, 0.0, -2.0])  # the state stopped updating
    assert not cmd.ok and "stale" in cmd.reason


def test_mrac_fallback_on_diverging_error():
    ctrl = _engaged()
    cmd = ctrl.update(0.008, state(0.008, p=(3.0, 0.0, -2.0)), [0.0, 0.0, -2.0])
    assert not cmd.ok and "diverging" in cmd.reason


def test_l1_fallback_on_nan_and_estimate_loss():
    z = np.zeros(3)
    for bad, word in ((state(0.01, v=(math.nan, 0, 0)), "nan"),
                      (state(0.01, valid=False), "estimate lost")):
        l1 = L1Augmentation(L1Design())
        assert l1.update(0.0, state(), [0, 0, -2], z, z).ok
        cmd = l1.update(0.01, bad, [0, 0, -2], z, z)
        assert not cmd.ok and word in cmd.reason and l1.status()["fallback"]


def test_l1_estimates_a_constant_disturbance():
    """Plant = the L1 reference model + constant sigma, with the known set-point delay:
    sigma_hat -> sigma and the position error -> 0."""
    D = L1Design(delay=0.05)
    l1 = L1Augmentation(D)
    sigma = np.array([-1.5, 0.8])
    dt = 0.004
    x, v = np.zeros(2), np.zeros(2)
    sent = []
    p_d = np.array([0.0, 0.0, -2.0])
    z = np.zeros(3)
    for k in range(2500):
        t = k * dt
        cmd = l1.update(t, VehicleState(t, np.r_[x, -2.0], np.r_[v, 0.0], LEVEL), p_d, z, z)
        assert cmd.ok
        sent.append(cmd)
        lag = round(D.delay / dt)
        a_ff = sent[-1 - lag].acceleration[:2] if len(sent) > lag else np.zeros(2)
        acc = D.b * (a_ff + D.K_v * (D.K_p * (p_d[:2] - x) - v)) + sigma
        x, v = x + dt * v, v + dt * acc
    np.testing.assert_allclose(l1.sigma_hat, sigma, atol=0.02)
    assert np.linalg.norm(x) < 0.01
    assert np.all(np.abs(l1.sigma_hat) <= D.sigma_max)

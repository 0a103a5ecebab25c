"""L1 augmentation (thesis §10.4.1): the divergence check and the fast-adaptation loop.

Narrow unit tests on the clock-free core, and one in-process SITL hover (fcu_sim harness)."""

import numpy as np

from fcc.adaptive.cascade import VehicleState
from fcc.adaptive.l1 import L1Augmentation, L1Design


def _state(t, p, v=(0.0, 0.0, 0.0)):
    return VehicleState(t, np.asarray(p, float), np.asarray(v, float),
                        np.array([1.0, 0.0, 0.0, 0.0]), True)


def test_a_learnt_setpoint_metres_ahead_is_not_divergence():
    # an ILC table leads the vehicle by metres (|G(j pi)| ~ 0.2 for eq. 9.12): the check is
    # against the ideal reference system, which starts where the vehicle is
    l1 = L1Augmentation(L1Design(delay=0.0))
    for k in range(5):
        cmd = l1.update(0.01 * k, _state(0.01 * k, [0.0, 0.0, -2.0]), [2.5, 0.0, -2.0],
                        np.zeros(3), np.zeros(3))
        assert cmd.ok, cmd.reason
    assert not l1.fallback


def test_leaving_the_reference_system_is_divergence():
    l1 = L1Augmentation(L1Design(delay=0.0, e_max=2.0))
    t, ok = 0.0, True
    # set-points hold the origin, the vehicle drifts away at 1 m/s: the ideal system stays
    while ok and t < 5.0:
        cmd = l1.update(t, _state(t, [1.0 * t, 0.0, -2.0], [1.0, 0.0, 0.0]),
                        [0.0, 0.0, -2.0], np.zeros(3), np.zeros(3))
        ok, t = cmd.ok, t + 0.01
    assert not ok and cmd.reason == "diverging error"
    assert 1.9 < t < 2.6  # |p - p_ref| > 2 m once the vehicle is ~2 m out


def test_fast_adaptation_loop_is_damped():
    # predictor error + adaptation: s^2 + a_s s + Gamma p_s, zeta = a_s / (2 sqrt(Gamma p_s))
    D = L1Design()
    zeta = D.a_s / (2.0 * np.sqrt(D.Gamma * D.p_s))
    assert zeta > 0.3  # 0.354 (Gamma = 4e3); Gamma = 2e4 had 0.158


def test_sigma_hat_stays_small_in_a_sitl_hover():
    """With Gamma = 2e4 (zeta 0.16) sigma_hat grew to its 8 m/s^2 bound within 6 s of
    hover (u_ad +-4.4 m/s^2 at ~30 rad/s); the damped design keeps it near zero."""
    from fcu_sim.control.position import TrajectorySetpoint
    from fcu_sim.harness import Simulation
    from learnfly.px4 import NavState

    sim = Simulation.create("antx", seed=1)
    sim.arm()
    sim.takeoff(2.0)
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.start_offboard()
    hover = np.array([0.0, 1.0, -2.0])
    sim.stream_position(lambda t: hover, 20.0, 0.0)
    sim.run(4.0)
    sim.remove_task("offboard")
    l1 = L1Augmentation(L1Design.from_params(sim.params, delay=sim.setpoint_delay))
    peak = []

    def task(s, t):
        est = s.estimate
        cmd = l1.update(t, VehicleState(t, est.position.copy(), est.velocity.copy(),
                                        s.truth.quaternion, True), hover, np.zeros(3),
                        np.zeros(3))
        s.send(TrajectorySetpoint(cmd.position, cmd.velocity, cmd.acceleration, 0.0))
        peak.append(float(np.abs(l1.sigma_hat).max()))

    sim.add_task(0.01, task, "fcc-l1")
    sim.run(8.0)
    assert not l1.fallback
    assert max(peak[-300:]) < 0.5  # m/s^2 (Gamma = 2e4: 8.0, the projection bound)
    assert np.linalg.norm(sim.truth.position[:2] - hover[:2]) < 0.02

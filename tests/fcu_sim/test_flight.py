"""Closed-loop flights in the harness: hover, step, take-off and landing, determinism."""

import math

import numpy as np
import pytest

from fcu_sim.harness import Simulation
from learnfly.px4 import LandedState, NavState


def test_hover_60s_with_all_noise_is_within_2cm_rms_and_does_not_drift(antx_hovering):
    sim = antx_hovering
    target = sim.commander._target.copy()
    errors = []
    for _ in range(600):
        sim.run(0.1)
        errors.append(sim.truth.position - target)
    e = np.array(errors)
    rms_xy = math.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1)))
    assert rms_xy < 0.02  # issue 2 acceptance: horizontal RMS < 2 cm over 60 s, seed 1
    # no drift: the mean of the last 20 s is as close to the target as the first 20 s
    assert np.linalg.norm(e[-200:, :2].mean(axis=0)) < 0.01
    assert np.max(np.abs(e[:, 2])) < 0.05
    assert sim.nav_state == NavState.AUTO_LOITER and sim.landed_state == LandedState.IN_AIR


def step_response(hovering, vehicle: str, seed: int = 3, param: tuple[str, float] | None = None):
    """1 m offboard step in x: returns (overshoot %, 5 % settling time s, final error m)."""
    sim = hovering(vehicle, seed=seed)
    if param:
        sim.params.set(*param)
    assert sim.start_offboard()
    x0 = sim.truth.position.copy()
    target = x0 + np.array([1.0, 0.0, 0.0])
    sim.stream_position(lambda t: target, yaw=sim.estimate.yaw)
    xs = []
    for _ in range(1000):
        sim.run(0.01)
        xs.append(sim.truth.position[0] - x0[0])
    xs = np.array(xs)
    outside = np.flatnonzero(np.abs(xs - 1.0) > 0.05)
    settle = (outside[-1] + 1) * 0.01 if outside.size else 0.0
    return 100 * (xs.max() - 1.0), settle, abs(xs[-1] - 1.0)


@pytest.mark.parametrize("vehicle", ["antx", "adam0"])
def test_1m_step_settles_like_px4(hover, vehicle):
    overshoot, settle, final = step_response(hover, vehicle)
    # measured: antx 4.9 % / 2.2 s, adam0 5.5 % / 3.7 s (well damped, as eq. 9.12's ζ ≈ 0.6)
    assert 0.0 < overshoot < 15.0
    assert settle < 5.0
    assert final < 0.02


def test_changing_mpc_xy_p_changes_the_step_response(hover):
    slow = step_response(hover, "antx", param=("MPC_XY_P", 0.5))
    nominal = step_response(hover, "antx")
    assert slow[1] > nominal[1] + 0.5  # a lower position gain settles measurably later


def test_takeoff_hold_land_and_auto_disarm():
    sim = Simulation.create("antx", seed=2)
    assert sim.arm() and sim.armed
    assert sim.takeoff(1.5)
    assert sim.nav_state == NavState.AUTO_TAKEOFF
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 15.0)
    sim.run(3.0)
    assert sim.truth.position[2] == pytest.approx(-1.5, abs=0.05)
    assert sim.landed_state == LandedState.IN_AIR
    assert sim.land()
    assert sim.run_until(lambda s: s.landed_state == LandedState.ON_GROUND, 10.0)
    assert sim.truth.on_ground and abs(sim.truth.position[2]) < 1e-9
    # COM_DISARM_LAND = 2 s after the touchdown
    assert sim.armed
    sim.run(2.5)
    assert not sim.armed
    texts = [t for _, t in sim.commander.messages]
    assert "Landing detected" in texts and any("auto disarm after landing" in t for t in texts)


def test_auto_disarm_if_armed_and_never_took_off():
    sim = Simulation.create("antx", seed=2)
    assert sim.arm()
    sim.run(9.0)
    assert sim.armed
    sim.run(1.5)  # COM_DISARM_PRFLT = 10 s
    assert not sim.armed


def test_prearm_check_refuses_without_position_and_force_overrides():
    sim = Simulation.create("antx", seed=2)
    sim.vision_enabled = False  # the cameras do not see the vehicle: no position
    sim.params.set("EKF2_NOAID_TOUT", 500000)
    sim.run(1.5)
    assert not sim.arm()
    assert any("Arming denied" in t for _, t in sim.commander.messages)
    assert sim.arm(force=True)


def test_disarm_in_air_is_refused_unless_forced(antx_hovering):
    sim = antx_hovering
    assert not sim.disarm()
    assert sim.armed


def test_offboard_refused_without_stream_and_accepted_with_it(antx_hovering):
    sim = antx_hovering
    assert not sim.set_mode(NavState.OFFBOARD)
    assert sim.start_offboard()
    assert sim.nav_state == NavState.OFFBOARD


def test_offboard_loss_holds_then_lands(hover):
    sim = hover(seed=4)
    assert sim.start_offboard()
    sim.run(2.0)
    sim.remove_task("offboard")  # the stream stops
    t_stop = sim.t
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 2.0)
    assert sim.t - t_stop == pytest.approx(1.0 + sim.setpoint_delay, abs=0.1)  # COM_OF_LOSS_T
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LAND, 6.0)
    assert sim.t - t_stop == pytest.approx(6.0 + sim.setpoint_delay, abs=0.1)  # + COM_FAIL_ACT_T
    assert sim.run_until(lambda s: not s.armed, 15.0)


def test_invalid_setpoints_are_refused_and_counted(antx_hovering):
    sim = antx_hovering
    assert sim.start_offboard()
    before = sim.truth.position.copy()
    sim.send_position([math.nan, math.nan, math.nan])  # all NaN: not a keep-alive
    sim.send_position([math.inf, 0.0, -2.0])
    sim.send_attitude([2.0, 0.0, 0.0, 0.0], 0.5)  # not a unit quaternion
    sim.run(1.0)
    assert sim.rejected_setpoints == 3
    assert np.linalg.norm(sim.truth.position - before) < 0.05


def test_nan_semantics_velocity_only_setpoint(antx_hovering):
    from fcu_sim.control.position import TrajectorySetpoint

    sim = antx_hovering
    assert sim.start_offboard()
    sim.remove_task("offboard")
    z = sim.truth.position[2]

    def stream(s, t):
        sp = TrajectorySetpoint.empty()
        sp.velocity[:] = (0.5, 0.0, math.nan)
        sp.position[2] = z
        s.send(sp)

    sim.add_task(0.05, stream, "offboard")
    x0 = sim.truth.position[0]
    sim.run(4.0)
    assert sim.truth.velocity[0] == pytest.approx(0.5, abs=0.05)
    assert sim.truth.position[0] - x0 > 1.5
    assert sim.truth.position[2] == pytest.approx(z, abs=0.05)


def test_same_seed_same_flight_different_seed_different_noise():
    def fly(seed):
        sim = Simulation.create("antx", seed=seed)
        sim.arm()
        sim.takeoff(1.0)
        sim.run(5.0)
        return sim.truth.position

    assert np.array_equal(fly(7), fly(7))
    assert not np.array_equal(fly(7), fly(8))


def test_standalone_gps_flight_without_vision():
    sim = Simulation.create("antx", seed=5)
    sim.params.set("EKF2_EV_CTRL", 0)  # no vision source: the GPS-like position is fused
    sim.params.set("EKF2_HGT_REF", 1)
    sim.vision_enabled = False
    assert sim.arm()
    assert sim.takeoff(2.0)
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.run(10.0)
    est = sim.autopilot.estimator.status
    assert est.gps_fused and not est.vision_fused
    assert np.linalg.norm(sim.truth.position - np.array([0, 0, -2.0])) < 0.5


def test_vision_loss_in_flight_descends_and_lands(hover):
    sim = hover(seed=6)
    sim.vision_enabled = False
    sim.run(0.5)
    assert sim.nav_state == NavState.AUTO_LOITER  # coasting
    assert sim.run_until(lambda s: s.nav_state == NavState.DESCEND, 2.0)
    assert sim.run_until(lambda s: s.landed_state == LandedState.ON_GROUND, 15.0)
    assert any("no local position" in t for _, t in sim.commander.messages)

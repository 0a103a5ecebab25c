"""The compiled vehicle step (fcu_sim/kernels.py) against the objects' own per-tick faces:
the same trajectory, live parameters, readable state."""

import math

import numpy as np

from fcu_sim.harness import Simulation
from fcu_sim.physics.rotation import quat_to_dcm
from fcu_sim.physics.sensors import NOISE_BLOCK


class PerTick(Simulation):
    """The harness with the stretch replaced by the objects' faces, one tick at a time:
    ``Imu.sample``, ``Autopilot.inner_update``, ``Quadrotor.step``."""

    def _advance(self, end: int) -> None:
        b = self.body
        while self.tick < end:
            if self.tick % self._inner_period == 0:
                v = b.velocity.copy()
                a = (v - self._v_prev_imu) / (self._inner_period * self.dt)
                self._v_prev_imu = v
                a[2] -= self.vehicle.body.gravity
                force = quat_to_dcm(b.quaternion).T @ a
                gyro, accel = self.imu.sample(b.rates.copy(), force)
                motors = self.autopilot.inner_update(self.t, gyro, accel)
                self._omega_ref = motors * self.vehicle.body.omega_max
            b.step(self.dt, self._omega_ref)
            self.tick += 1


def fly(cls, seed: int = 4, param: tuple[str, float] | None = None) -> np.ndarray:
    """Take off, hold, offboard position steps, then attitude and body-rate set-points;
    returns the true state every 20 ms (12 s: past one IMU noise block)."""
    sim = cls.create("antx", seed=seed)
    rows = []

    def run(seconds: float) -> None:
        for _ in range(round(seconds / 0.02)):
            sim.run(0.02)
            rows.append(np.concatenate([sim.body.x, sim.estimate.position,
                                        sim.autopilot.motors]))

    assert sim.arm()
    sim.takeoff(1.5)
    run(5.0)
    if param:
        sim.params.set(*param)
    assert sim.start_offboard()
    hold = sim.estimate.position.copy()
    sim.stream_position(lambda t: hold + np.array([0.5, -0.3, 0.0]), yaw=0.2)
    run(4.0)
    sim.remove_task("offboard")
    q = sim.body.quaternion.copy()
    sim.add_task(0.05, lambda s, t: s.send_attitude(q, s.vehicle.hover_thrust), "offboard")
    run(1.5)
    assert sim.imu.index[0] == math.ceil(sim.tick / 4) - NOISE_BLOCK  # one refill happened
    return np.array(rows)


def test_compiled_stretch_flies_the_same_trajectory_as_the_per_tick_faces():
    a, b = fly(Simulation), fly(PerTick)
    assert np.abs(a - b).max() < 1e-9
    assert np.ptp(a[:, 0]) > 0.3  # it did fly the steps


def test_a_parameter_set_mid_flight_reaches_the_compiled_rate_loop():
    base = fly(Simulation)
    changed = fly(Simulation, param=("MC_ROLLRATE_P", 0.05))
    n_before = round(5.0 / 0.02)
    assert np.array_equal(base[:n_before], changed[:n_before])  # same until the change
    assert np.abs(base[n_before:, 10] - changed[n_before:, 10]).max() > 1e-3  # roll rate


def test_state_stays_readable_through_the_objects():
    sim = Simulation.create("antx", seed=2)
    sim.arm()
    sim.takeoff(1.0)
    sim.run(4.0)
    ap = sim.autopilot
    assert sim.truth.position[2] < -0.8
    assert np.all((ap.motors > 0.2) & (ap.motors < 0.8))
    assert abs(np.linalg.norm(ap.estimator.q) - 1.0) < 1e-9
    assert np.abs(ap.estimator.q - sim.body.quaternion).max() < 0.05
    assert np.abs(ap.rate_control.gyro_lpf.d1).max() < 1.0  # the filter state moves in place
    assert math.isfinite(ap.rate_sp[0]) and np.abs(ap.rate_sp).max() < 1.0

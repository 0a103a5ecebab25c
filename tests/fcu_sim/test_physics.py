"""Physics: free fall, torque-free rotation, quaternion norm, hover thrust, ground contact."""

from dataclasses import replace

import numpy as np
import pytest

from fcu_sim.physics.quadrotor import N_STATE, Quadrotor
from fcu_sim.physics.rotation import euler_to_quat, quat_to_dcm
from fcu_sim.vehicle import load_vehicle


def _body(drag: bool = True, **kw):
    body = load_vehicle("antx").body
    if not drag:
        body = replace(body, c_drag=0.0, k_rotor_drag=0.0)
    return replace(body, **kw) if kw else body


def _state(z=-10.0, q=(1.0, 0, 0, 0), omega=(0, 0, 0), rotor=0.0):
    x = np.zeros(N_STATE)
    x[2] = z
    x[6:10] = q
    x[10:13] = omega
    x[13:17] = rotor
    return x


def test_free_fall_accelerates_at_g():
    quad = Quadrotor(_body(drag=False), _state(z=-100.0))
    for _ in range(1000):
        quad.step(1e-3, np.zeros(4))
    g = quad.params.gravity
    # RK4 is exact for constant acceleration: the bound is round-off
    assert abs(quad.velocity[2] - g * 1.0) / g < 1e-6
    assert abs((quad.position[2] + 100.0) - 0.5 * g) / (0.5 * g) < 1e-6
    assert np.allclose(quad.velocity[:2], 0.0)


def test_torque_free_tumbling_conserves_angular_momentum_and_unit_quaternion():
    body = _body(drag=False, gravity=0.0, inertia=np.diag([3.0e-4, 4.5e-4, 6.8e-4]))
    quad = Quadrotor(body, _state(q=euler_to_quat(0.3, -0.2, 1.0), omega=(3.0, -5.0, 8.0)))
    J = body.inertia

    def momentum():
        return quat_to_dcm(quad.quaternion) @ (J @ quad.rates)

    L0 = momentum()
    worst_norm = 0.0
    for _ in range(10_000):  # 10 s at 1 kHz
        quad.step(1e-3, np.zeros(4))
        worst_norm = max(worst_norm, abs(np.linalg.norm(quad.quaternion) - 1.0))
    drift = np.linalg.norm(momentum() - L0) / np.linalg.norm(L0)
    assert drift < 1e-6
    assert worst_norm < 1e-12
    # kinetic energy is conserved too (an independent check of the Euler equations)
    assert 0.5 * quad.rates @ J @ quad.rates == pytest.approx(
        0.5 * np.array([3.0, -5.0, 8.0]) @ J @ np.array([3.0, -5.0, 8.0]), rel=1e-6)


def test_hover_needs_the_thrust_the_parameters_predict():
    body = _body()
    omega_h = body.hover_omega()
    assert 4 * body.k_f * omega_h**2 == pytest.approx(body.mass * body.gravity, rel=1e-12)
    quad = Quadrotor(body, _state(z=-2.0, rotor=omega_h))
    for _ in range(2000):
        quad.step(1e-3, np.full(4, omega_h))
    assert abs(quad.position[2] + 2.0) < 1e-9
    assert np.linalg.norm(quad.rates) < 1e-12
    # 1 % less speed: 2 % less thrust, the vehicle sinks at 0.02 g (drag off)
    quad = Quadrotor(_body(drag=False), _state(z=-2.0, rotor=0.99 * omega_h))
    for _ in range(1000):
        quad.step(1e-3, np.full(4, 0.99 * omega_h))
    assert quad.velocity[2] == pytest.approx((1 - 0.99**2) * body.gravity, rel=1e-3)


def test_rests_on_the_ground_for_60_s_and_takes_off_cleanly():
    body = _body()
    quad = Quadrotor(body, _state(z=0.0))
    idle = np.full(4, 0.3 * body.hover_omega())
    for _ in range(60_000):
        quad.step(1e-3, idle)
        assert quad.position[2] == 0.0  # no sinking, no bouncing
    assert np.all(quad.position == 0.0) and np.all(quad.velocity == 0.0)
    # full thrust lifts it off at once, with no jump in position
    full = np.full(4, body.omega_max)
    for _ in range(200):
        quad.step(1e-3, full)
    assert quad.position[2] < -0.01 and np.all(np.abs(quad.position[:2]) < 1e-9)


def test_motor_lag_has_separate_up_and_down_time_constants():
    body = _body()
    quad = Quadrotor(body, _state(z=-5.0, rotor=0.0))
    target = np.full(4, 1000.0)
    for _ in range(round(body.tau_up * 1000)):
        quad.step(1e-3, target)
    assert quad.rotor_speeds[0] == pytest.approx(1000.0 * (1 - np.exp(-1)), rel=1e-3)
    quad = Quadrotor(body, _state(z=-5.0, rotor=1000.0))
    for _ in range(round(body.tau_down * 1000)):
        quad.step(1e-3, np.zeros(4))
    assert quad.rotor_speeds[0] == pytest.approx(1000.0 * np.exp(-1), rel=1e-3)


def test_body_drag_and_external_wrench():
    body = _body(gravity=0.0)
    quad = Quadrotor(body, _state(z=-5.0))
    quad.x[3] = 2.0  # 2 m/s north
    out = np.empty(N_STATE)
    from fcu_sim.physics.quadrotor import _derivative

    _derivative(quad.x, np.zeros(4), body.kernel_params, quad.f_ext, quad.tau_ext, quad.wind, out)
    # f_e = -c_D |v| v (thesis §2.4)
    assert out[3] == pytest.approx(-body.c_drag * 2.0 * 2.0 / body.mass, rel=1e-12)
    quad.f_ext[:] = (0.0, 0.5, 0.0)
    quad.x[3] = 0.0
    _derivative(quad.x, np.zeros(4), body.kernel_params, quad.f_ext, quad.tau_ext, quad.wind, out)
    assert out[4] == pytest.approx(0.5 / body.mass, rel=1e-12)


def test_rk4_lanes_steps_each_member_as_the_single_vehicle_bit_for_bit():
    """The block driver (member innermost, vectorised) and the single vehicle run one
    source: every lane equals rk4_inplace on that member, on the floor, on the rig, with
    saturated and negative rotor references, in a partly filled block."""
    from fcu_sim.batch_pack import from_blocks, to_blocks
    from fcu_sim.physics.quadrotor import LANES, RIG_PITCH_X, rk4_inplace, rk4_lanes

    rng = np.random.default_rng(7)
    n = LANES - 3  # a partly filled block
    bodies = [_body(mass=0.8 + 0.4 * rng.random()) for _ in range(n)]
    bodies[2] = _body(rig=RIG_PITCH_X)
    X = np.array([_state(z=-2.0, rotor=1000.0) for _ in range(n)])
    X[:, 3:6] = 0.3 * rng.standard_normal((n, 3))
    X[:, 10:13] = 0.5 * rng.standard_normal((n, 3))
    q = 1.0 + 0.1 * rng.standard_normal((n, 4))
    X[:, 6:10] = q / np.linalg.norm(q, axis=1)[:, None]
    X[:, 13:17] *= 1.0 + 0.1 * rng.standard_normal((n, 4))
    X[0, 2], X[1, 2] = 0.0, 1e-4  # on and just below the floor, rotors slow
    X[:2, 13:17] = 100.0
    ref = X[:, 13:17] * (1.0 + 0.05 * rng.standard_normal((n, 4)))
    ref[3, 0], ref[4, 1] = 1e9, -5.0
    prm = np.array([b.kernel_params for b in bodies])
    f_ext, tau_ext = 0.2 * rng.standard_normal((n, 3)), 0.01 * rng.standard_normal((n, 3))
    wind = rng.standard_normal((n, 3))
    blocks = [to_blocks(a)[0] for a in (X, ref, prm, f_ext, tau_ext, wind)]
    work, og = np.empty((5, blocks[0].size)), np.zeros(n, dtype=np.int64)
    solo = X.copy()
    ground = np.zeros(n, dtype=bool)
    for _ in range(50):
        rk4_lanes(*blocks, 1e-3, work, og)
        for k in range(n):
            ground[k] = rk4_inplace(solo[k], ref[k], prm[k], f_ext[k], tau_ext[k], wind[k],
                                    1e-3, np.empty((5, N_STATE)))
    assert np.array_equal(from_blocks(blocks[0][None], n), solo)  # bit for bit
    assert np.array_equal(og.astype(bool), ground)
    assert ground[0] and not ground[5]
    assert np.abs(solo - X).max() > 1e-3  # the members moved

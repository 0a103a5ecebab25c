"""Unit tests of the cascade pieces against closed forms."""

import math

import numpy as np
import pytest

from fcu_sim.control.allocation import QuadXAllocator
from fcu_sim.control.attitude import AttitudeControl, thrust_to_attitude
from fcu_sim.control.position import PositionControl, TrajectorySetpoint
from fcu_sim.physics.rotation import euler_to_quat, quat_to_dcm, quat_to_euler
from fcu_sim.vehicle import load_vehicle
from learnfly.px4 import ParamStore


def test_thrust_to_attitude_hover_and_tilt():
    q, thrust = thrust_to_attitude(np.array([0.0, 0.0, -0.5]), 0.3)
    assert thrust == pytest.approx(0.5)
    assert quat_to_euler(q) == pytest.approx((0.0, 0.0, 0.3), abs=1e-12)
    # thrust tilted towards north: nose down (negative pitch) in NED/FRD
    q, _ = thrust_to_attitude(np.array([0.1, 0.0, -0.5]), 0.0)
    roll, pitch, yaw = quat_to_euler(q)
    assert pitch == pytest.approx(-math.atan2(0.1, 0.5), abs=1e-12)
    assert roll == pytest.approx(0.0, abs=1e-12) and yaw == pytest.approx(0.0, abs=1e-12)
    assert quat_to_dcm(q)[:, 2] @ np.array([0.1, 0, -0.5]) < 0  # body z opposes the thrust


def test_position_control_hover_gives_hover_thrust_and_p_gain():
    params = ParamStore({"MPC_THR_HOVER": 0.4})
    pc = PositionControl(params)
    sp = TrajectorySetpoint.hold(np.zeros(3), 0.0)
    thr, ok = pc.update(sp, np.zeros(3), np.zeros(3), np.zeros(3), 0.01)
    assert ok and thr == pytest.approx([0.0, 0.0, -0.4])
    sp = TrajectorySetpoint.hold(np.array([1.0, 0.0, 0.0]), 0.0)
    pc.reset_integral()
    pc.update(sp, np.zeros(3), np.zeros(3), np.zeros(3), 0.01)
    assert pc.vel_sp[0] == pytest.approx(params["MPC_XY_P"] * 1.0)
    kp_kv = params["MPC_XY_P"] * params["MPC_XY_VEL_P_ACC"]
    assert pc.acc_sp[0] == pytest.approx(kp_kv)


def test_position_control_nan_semantics_and_tilt_limit():
    params = ParamStore()
    pc = PositionControl(params)
    sp = TrajectorySetpoint.empty()
    sp.acceleration[:] = (20.0, 0.0, 0.0)  # acceleration only, far beyond the tilt limit
    thr, ok = pc.update(sp, np.zeros(3), np.zeros(3), np.zeros(3), 0.01)
    assert ok
    tilt = math.atan2(np.linalg.norm(thr[:2]), -thr[2])
    assert tilt == pytest.approx(math.radians(params["MPC_TILTMAX_AIR"]), abs=1e-9)
    assert math.isnan(pc.vel_sp[0])  # no position, no velocity: no velocity set-point
    assert not TrajectorySetpoint.empty().is_valid()


def test_velocity_limit_gives_p_priority():
    params = ParamStore({"MPC_XY_VEL_MAX": 2.0})
    pc = PositionControl(params)
    sp = TrajectorySetpoint.hold(np.array([100.0, 0.0, 0.0]), 0.0)
    sp.velocity[:] = (0.0, 5.0, 0.0)
    pc.update(sp, np.zeros(3), np.zeros(3), np.zeros(3), 0.01)
    assert np.linalg.norm(pc.vel_sp[:2]) == pytest.approx(2.0)
    assert pc.vel_sp[0] == pytest.approx(2.0)  # the P part (north) wins over the feed-forward


def test_allocation_quad_x():
    v = load_vehicle("antx")
    alloc = QuadXAllocator(v.body.rotor_positions, v.body.rotor_spin, v.body.k_m, ParamStore())
    u = alloc.allocate(np.zeros(3), 0.4)
    assert u == pytest.approx([0.4] * 4)
    u = alloc.allocate(np.array([0.1, 0.0, 0.0]), 0.4)  # roll right: left motors up
    left = [1, 2]  # motors 2 (rear-left) and 3 (front-left)
    right = [0, 3]
    assert np.all(u[left] > 0.4) and np.all(u[right] < 0.4)
    assert u.sum() == pytest.approx(1.6)
    u = alloc.allocate(np.array([0.0, 0.0, 0.1]), 0.4)  # yaw right: CCW motors 1, 2 up
    assert u[0] > 0.4 and u[1] > 0.4 and u[2] < 0.4 and u[3] < 0.4
    # saturation: yaw is given up first, roll kept
    u = alloc.allocate(np.array([0.5, 0.0, 1.0]), 0.9)
    assert np.all(u <= 1.0) and np.all(u >= 0.0)
    assert alloc.saturation_positive[2]


def test_thr_mdl_fac_inverts_the_thrust_curve():
    params = ParamStore({"THR_MDL_FAC": 0.6})
    v = load_vehicle("antx")
    alloc = QuadXAllocator(v.body.rotor_positions, v.body.rotor_spin, v.body.k_m, params)
    thrust = np.array([0.0, 0.2, 0.5, 1.0])
    u = alloc.motor_outputs(thrust)
    assert 0.6 * u**2 + 0.4 * u == pytest.approx(thrust)


def test_attitude_control_error_direction_and_yaw_weight():
    params = ParamStore()
    ac = AttitudeControl(params)
    q = euler_to_quat(0.0, 0.0, 0.0)
    rate = ac.update(q, euler_to_quat(0.1, 0.0, 0.0))
    assert rate[0] == pytest.approx(params["MC_ROLL_P"] * 2 * math.sin(0.05), rel=1e-9)
    assert abs(rate[1]) < 1e-12 and abs(rate[2]) < 1e-12
    rate = ac.update(q, euler_to_quat(0.0, 0.0, 0.1))
    # yaw: the weight halves nothing at small angles; gain MC_YAW_P / weight on weighted error
    assert rate[2] == pytest.approx(params["MC_YAW_P"] * 2 * math.sin(0.05 * 0.4) / 0.4,
                                    rel=1e-6)

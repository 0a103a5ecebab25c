"""The scalar, allocation-free position loop and Kalman helpers give the same bits as the
NumPy expressions they replaced (kept here as references), NaN set-points included."""

import math

import numpy as np
import pytest
from numba import njit

from fcu_sim import kalman
from fcu_sim.blas_order import dot2, dot3, gemm_dot3, gemv_dot3
from fcu_sim.control.attitude import thrust_to_attitude
from fcu_sim.control.filters import derivative_lp1p_update, lp1p_apply
from fcu_sim.control.position import G, position_control_step
from fcu_sim.physics.rotation import cross3, dcm_to_quat, norm3

N = 20_000


# ---- the former NumPy forms ---------------------------------------------------------------
@njit
def ref_constrain_xy(v0, v1, max_norm):
    total = v0 + v1
    if math.sqrt(total @ total) <= max_norm:
        return total
    n0 = math.sqrt(v0 @ v0)
    if n0 >= max_norm:
        return v0 / n0 * max_norm
    a = v1 @ v1
    if a < 1e-18:
        return v0
    b = 2.0 * (v0 @ v1)
    c = v0 @ v0 - max_norm**2
    s = (-b + math.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a)
    return v0 + s * v1


@njit
def ref_limit_tilt(body_unit, max_angle):
    dot = min(max(body_unit[2], -1.0), 1.0)
    if math.acos(dot) <= max_angle:
        return body_unit
    rejection = body_unit.copy()
    rejection[2] = 0.0
    n = math.sqrt(rejection @ rejection)
    if n < 1e-9:
        rejection = np.array([1.0, 0.0, 0.0])
    else:
        rejection = rejection / n
    out = math.sin(max_angle) * rejection
    out[2] = math.cos(max_angle)
    return out


@njit
def ref_position_control(p_sp, v_sp_ff, a_sp_ff, pos, vel, vel_dot, dt, Kp, Kv, Ki, Kd,
                         limits, vel_int):
    vel_max_xy, vel_max_up, vel_max_dn, thr_hover, thr_min, thr_max, thr_xy_marg, tilt = limits
    vel_sp_pos = np.where(np.isfinite(p_sp), (p_sp - pos) * Kp, 0.0)
    vel_ff = np.where(np.isfinite(v_sp_ff), v_sp_ff, 0.0)
    has_vel = np.isfinite(p_sp) | np.isfinite(v_sp_ff)
    vel_sp = vel_sp_pos + vel_ff
    vel_sp[:2] = ref_constrain_xy(vel_sp_pos[:2], vel_ff[:2], vel_max_xy)
    vel_sp[2] = min(max(vel_sp[2], -vel_max_up), vel_max_dn)
    vel_sp = np.where(has_vel, vel_sp, np.nan)
    vel_error = np.where(has_vel, vel_sp - vel, 0.0)
    acc_fb = np.where(has_vel, Kv * vel_error + vel_int - Kd * vel_dot, 0.0)
    acc_sp = acc_fb + np.where(np.isfinite(a_sp_ff), a_sp_ff, 0.0)
    body_z = np.array([-acc_sp[0], -acc_sp[1], G])
    body_z = ref_limit_tilt(body_z / math.sqrt(body_z @ body_z), tilt)
    collective = (acc_sp[2] * (thr_hover / G) - thr_hover) / body_z[2]
    thr_sp = body_z * min(collective, -thr_min)
    if (thr_sp[2] >= -thr_min and vel_error[2] >= 0.0) or (
        thr_sp[2] <= -thr_max and vel_error[2] <= 0.0
    ):
        vel_error[2] = 0.0
    thr_xy_norm = math.sqrt(thr_sp[0] ** 2 + thr_sp[1] ** 2)
    allocated_xy = min(thr_xy_norm, thr_xy_marg)
    thr_sp[2] = max(thr_sp[2], -math.sqrt(max(thr_max**2 - allocated_xy**2, 0.0)))
    thr_max_xy = math.sqrt(max(thr_max**2 - thr_sp[2] ** 2, 0.0))
    if thr_xy_norm > thr_max_xy:
        thr_sp[:2] = thr_sp[:2] / thr_xy_norm * thr_max_xy
    acc_produced_xy = thr_sp[:2] * (G / thr_hover)
    if acc_sp[:2] @ acc_sp[:2] > acc_produced_xy @ acc_produced_xy:
        vel_error[:2] -= (2.0 / Kv[0]) * (acc_sp[:2] - acc_produced_xy)
    vel_int += vel_error * Ki * dt
    vel_int[2] = min(max(vel_int[2], -G), G)
    return thr_sp, vel_sp, acc_sp


@njit
def ref_thrust_to_attitude(thr_sp, yaw_sp):
    norm = norm3(thr_sp)
    body_z = -thr_sp / norm if norm > 1e-6 else np.array([0.0, 0.0, 1.0])
    y_c = np.array([-math.sin(yaw_sp), math.cos(yaw_sp), 0.0])
    body_x = cross3(y_c, body_z)
    if body_z[2] < 0.0:
        body_x = -body_x
    if abs(body_z[2]) < 1e-6:
        body_x = np.array([0.0, 0.0, 1.0])
    body_x = body_x / norm3(body_x)
    body_y = cross3(body_z, body_x)
    R = np.empty((3, 3))
    R[:, 0] = body_x
    R[:, 1] = body_y
    R[:, 2] = body_z
    return dcm_to_quat(R), norm


@njit
def ref_predict(x, P, F, B, Q, a):
    for i in range(3):
        x[i] = F @ x[i] + B * a[i]
        P[i] = F @ P[i] @ F.T + Q


@njit
def ref_update_position(x, P, axis, z, r):
    Pi = P[axis]
    s = Pi[0, 0] + r
    k = Pi[:, 0] / s
    x[axis] = x[axis] + k * (z - x[axis, 0])
    Pi = Pi - np.outer(k, Pi[0, :])
    P[axis] = 0.5 * (Pi + Pi.T)


@njit
def ref_derivative_lp1p(x, prev, alpha, state, dt):
    n = x.shape[0]
    if prev[n] == 0.0:
        prev[:n] = x
        prev[n] = 1.0
    d = (x - prev[:n]) / dt
    prev[:n] = x
    out = np.empty(n)
    lp1p_apply(alpha, state, d, out)
    return out


@njit
def ref_allocate(mix, torque, thrust, sat_pos, sat_neg):
    rp = mix[:, 0] * torque[0] + mix[:, 1] * torque[1]
    yaw = mix[:, 2] * torque[2]
    coll = mix[:, 3] * thrust
    sat_pos[:] = False
    sat_neg[:] = False
    u = coll + rp + yaw
    if u.max() > 1.0 or u.min() < 0.0:
        k = 1.0
        base = coll + rp
        for i in range(4):
            if yaw[i] > 0 and base[i] + yaw[i] > 1.0:
                k = min(k, max(0.0, (1.0 - base[i]) / yaw[i]))
            elif yaw[i] < 0 and base[i] + yaw[i] < 0.0:
                k = min(k, max(0.0, -base[i] / yaw[i]))
        if k < 1.0:
            sat_pos[2] = torque[2] > 0
            sat_neg[2] = torque[2] <= 0
        u = base + k * yaw
        if u.max() > 1.0 and u.min() - (u.max() - 1.0) >= 0.0:
            u = u - (u.max() - 1.0)
        elif u.min() < 0.0 and u.max() - u.min() <= 1.0:
            u = u - u.min()
        if u.max() > 1.0 + 1e-9 or u.min() < -1e-9:
            center = min(max(thrust, 0.0), 1.0)
            dev = u - center
            scale = 1.0
            for i in range(4):
                if dev[i] > 0:
                    scale = min(scale, (1.0 - center) / dev[i])
                elif dev[i] < 0:
                    scale = min(scale, center / -dev[i])
            u = center + dev * max(scale, 0.0)
            for a in range(2):
                sat_pos[a] = torque[a] > 0
                sat_neg[a] = torque[a] < 0
    return np.minimum(np.maximum(u, 0.0), 1.0)


@njit
def ref_curve(thrusts, f):
    b = 1.0 - f
    return (-b + np.sqrt(b * b + 4.0 * f * thrusts)) / (2.0 * f)


@njit
def ref_rate_pid(rate, rate_sp, angular_accel, dt, landed, gain_p, gain_i, gain_d, gain_ff,
                 int_lim, integral, sat_pos, sat_neg):
    rate_error = rate_sp - rate
    torque = gain_p * rate_error + integral - gain_d * angular_accel + gain_ff * rate_sp
    if not landed:
        for i in range(3):
            e = rate_error[i]
            if sat_pos[i]:
                e = min(e, 0.0)
            if sat_neg[i]:
                e = max(e, 0.0)
            i_factor = max(0.0, 1.0 - (e / math.radians(400.0)) ** 2)
            candidate = integral[i] + i_factor * gain_i[i] * e * dt
            integral[i] = min(max(candidate, -int_lim[i]), int_lim[i])
    return torque


# ---- the BLAS order ------------------------------------------------------------------------
@njit
def _blas_differences(A, B, M, out):
    for t in range(A.shape[0]):
        a, b, m = A[t], B[t], M[t]
        out[t, 0] = a @ b - dot3(a[0], a[1], a[2], b[0], b[1], b[2])
        out[t, 1] = a[:2] @ b[:2] - dot2(a[0], a[1], b[0], b[1])
        out[t, 2] = (m @ a)[1] - gemv_dot3(m[1, 0], m[1, 1], m[1, 2], a[0], a[1], a[2])
        out[t, 3] = (m @ m)[1, 2] - gemm_dot3(m[1, 0], m[1, 1], m[1, 2], m[0, 2], m[1, 2],
                                              m[2, 2])


def _require_blas_order() -> None:
    """Skip where the BLAS sums its short products differently from
    :mod:`fcu_sim.blas_order` (another OpenBLAS kernel): the former forms are not the
    reference there."""
    rng = np.random.default_rng(0)
    A, B = rng.standard_normal((2, 2000, 3))
    d = np.empty((2000, 4))
    _blas_differences(A, B, rng.standard_normal((2000, 3, 3)), d)
    if np.any(d != 0.0):
        pytest.skip("this BLAS sums short products in another order than fcu_sim.blas_order")


def _nan_some(rng, a, p=0.3):
    a = a.copy()
    a[rng.random(a.shape) < p] = np.nan
    return a


def _same(a, b) -> bool:
    """Bit for bit (signed zeros and NaN payloads included)."""
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    return a.shape == b.shape and bool(np.all(a.view(np.int64) == b.view(np.int64)))


def test_position_control_equals_the_numpy_form():
    _require_blas_order()
    rng = np.random.default_rng(1)
    for _ in range(N // 10):
        p_sp, v_ff, a_ff = (_nan_some(rng, rng.standard_normal(3) * s) for s in (3, 2, 4))
        pos, vel, vel_dot = rng.standard_normal((3, 3)) * [[2.0], [1.5], [3.0]]
        Kp, Kv, Ki, Kd = rng.uniform(0.2, 3.0, (4, 3))
        limits = np.array([rng.uniform(0.3, 5), rng.uniform(0.3, 3), rng.uniform(0.3, 2),
                           rng.uniform(0.3, 0.7), rng.uniform(0.05, 0.2), rng.uniform(0.6, 1.0),
                           rng.uniform(0.1, 0.5), rng.uniform(0.2, 1.2)])
        vi = rng.standard_normal(3)
        vi_ref = vi.copy()
        got = position_control_step(p_sp, v_ff, a_ff, pos, vel, vel_dot, 0.01, Kp, Kv, Ki, Kd,
                                    limits, vi)
        want = ref_position_control(p_sp, v_ff, a_ff, pos, vel, vel_dot, 0.01, Kp, Kv, Ki, Kd,
                                    limits, vi_ref)
        for g, w in zip(got, want, strict=True):
            assert _same(g, w), (g, w)
        assert _same(vi, vi_ref)


def test_thrust_to_attitude_equals_the_numpy_form():
    rng = np.random.default_rng(2)
    thr = rng.standard_normal((N, 3)) * 0.5
    thr[::7, :2] = 0.0  # vertical thrust
    thr[::11, 2] = 0.0  # horizontal thrust
    yaw = rng.uniform(-4, 4, N)
    for t, y in zip(thr, yaw, strict=True):
        q, n = thrust_to_attitude(t, y)
        q_ref, n_ref = ref_thrust_to_attitude(t, y)
        assert _same(q, q_ref) and _same(n, n_ref)


def test_kalman_equals_the_numpy_form():
    _require_blas_order()
    rng = np.random.default_rng(3)
    F, B = kalman.transition(0.01)
    Q = kalman.process_noise(0.01, 0.35, 1e-3)
    x, P = rng.standard_normal((3, 3)), np.zeros((3, 3, 3))
    P[:] = np.diag([1.0, 0.25, 0.01])
    x_ref, P_ref = x.copy(), P.copy()
    for k in range(N // 10):
        a = rng.standard_normal(3)
        kalman.predict(x, P, F, B, Q, a)
        ref_predict(x_ref, P_ref, F, B, Q, a)
        if k % 3 == 0:
            axis, z = k % 2, rng.standard_normal()
            kalman.update_position(x, P, axis, z, 1e-4)
            ref_update_position(x_ref, P_ref, axis, z, 1e-4)
        assert _same(x, x_ref) and _same(P, P_ref)
    Fg, Bg, Qg = rng.standard_normal((3, 3)), rng.standard_normal(3), rng.standard_normal((3, 3))
    Pg = rng.standard_normal((3, 3, 3))
    Pg_ref = Pg.copy()
    for _ in range(50):  # a general F too
        a = rng.standard_normal(3)
        kalman.predict(x, Pg, Fg, Bg, Qg, a)
        ref_predict(x_ref, Pg_ref, Fg, Bg, Qg, a)
        Pg /= np.abs(Pg).max()
        Pg_ref /= np.abs(Pg_ref).max()
        assert _same(x, x_ref) and _same(Pg, Pg_ref)


def test_derivative_filter_equals_the_former_form():
    rng = np.random.default_rng(4)
    prev, state = np.zeros(4), np.zeros(4)
    prev_ref, state_ref = prev.copy(), state.copy()
    for v in rng.standard_normal((500, 3)):
        derivative_lp1p_update(v, prev, 0.24, state, 0.01)
        out = ref_derivative_lp1p(v, prev_ref, 0.24, state_ref, 0.01)
        assert _same(state[:3], out) and _same(prev, prev_ref) and _same(state, state_ref)


def test_allocation_and_motor_curve_equal_the_numpy_form():
    from fcu_sim.control.allocation import allocate_with_priorities, thrust_curve_inverse

    rng = np.random.default_rng(5)
    mix = rng.standard_normal((4, 4))  # random signs and sizes reach every branch
    for _ in range(N // 4):
        torque, thrust = rng.standard_normal(3) * 0.6, rng.uniform(-0.2, 1.2)
        flags = np.zeros((4, 3), dtype=np.bool_)
        u = allocate_with_priorities(mix, torque, thrust, flags[0], flags[1])
        u_ref = ref_allocate(mix, torque, thrust, flags[2], flags[3])
        assert _same(u, u_ref) and np.array_equal(flags[:2], flags[2:])
        f = rng.uniform(0.0, 1.0)
        assert _same(thrust_curve_inverse(u, f), ref_curve(u, f))


def test_rate_pid_equals_the_numpy_form():
    from fcu_sim.control.rate import rate_pid

    rng = np.random.default_rng(6)
    for k in range(N // 10):
        rate, rate_sp, aa = rng.standard_normal((3, 3)) * 3
        gp, gi, gd, gff = rng.uniform(0, 0.3, (4, 3))
        lim = rng.uniform(0.1, 0.5, 3)
        integral = rng.uniform(-0.3, 0.3, 3)
        integral_ref = integral.copy()
        sat = rng.random((2, 3)) < 0.3
        torque = aa.copy()  # in place, as rate_update calls it
        rate_pid(rate, rate_sp, torque, 0.004, k % 5 == 0, gp, gi, gd, gff, lim, integral,
                 sat[0], sat[1], torque)
        want = ref_rate_pid(rate, rate_sp, aa, 0.004, k % 5 == 0, gp, gi, gd, gff, lim,
                            integral_ref, sat[0], sat[1])
        assert _same(torque, want) and _same(integral, integral_ref)

"""The compiled vehicle step: the rate-loop cascade and the physics advanced tick by tick in
nopython code between two Python-visible events.

One implementation of the cascade: :meth:`fcu_sim.autopilot.Autopilot.inner_update` calls
:func:`inner_step` for one IMU sample, and the harness calls :func:`advance` for a stretch
of physics ticks (the IMU samples at the rate-loop period, the attitude estimate, the gyro
and D-term filters, the attitude P and rate PID, the allocation, the motor curve and RK4).
The batch (:mod:`fcu_sim.batch`) runs the same rate-loop tick (:func:`inner_tick`) per
member and the RK4 of :func:`fcu_sim.physics.quadrotor.rk4_lanes` per block of members
(:func:`fly_batch`, :func:`fly_block`).
The rate-loop tick, the position loop, the vision path and the cascade functions they call
are compiled ``inline="always"``: numba inlines them in its IR into :func:`fly_block` and
:func:`advance`, the same operations in the same order (bit for bit) without a call per
function and member (docs/performance.md).
The state lives in the Python objects' arrays (estimator, rate controller, filters,
allocator, IMU, body), which the kernels update in place, so the objects stay the readable
face; the parameters are read from the :class:`~learnfly.px4.ParamStore` before each
stretch (a parameter only changes between stretches, from Python).

Argument groups (tuples of arrays, built by :meth:`Autopilot.kernel_args`):

* ``est = (q, gyro_bias, rates, acc_ned, acc_sum_n)`` -- :class:`fcu_sim.estimator.Estimator`
* ``rc = (gyro_coef, gyro_state, dgyro_coef, dgyro_state, prev_rate, gains, integral)``
* ``att = (gain, rate_limit, q_sp, body_rate_sp)``
* ``alloc = (mix, saturation_positive, saturation_negative)``
* ``cmd = [active, landed, body_rate_mode, yawspeed_ff, thrust, thr_mdl_fac, yaw_weight,
  k_tilt, k_bias]`` (see the ``CMD_*`` indices)
* ``out = (motors, rate_sp)``
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fcu_sim.borrow import borrow
from fcu_sim.control.allocation import allocate_into, thrust_curve_inverse_into
from fcu_sim.control.attitude import attitude_rate_setpoint_into, thrust_to_attitude_t
from fcu_sim.control.filters import derivative_lp1p_update, lp2p_apply
from fcu_sim.control.position import position_control_step, thrust_finite
from fcu_sim.control.rate import rate_update
from fcu_sim.estimator import attitude_predict, position_fuse_t, position_predict, yaw_pull
from fcu_sim.physics.quadrotor import LANES, rk4_inplace, rk4_lanes
from fcu_sim.physics.rotation import quat_to_dcm_t, quat_to_euler
from fcu_sim.physics.sensors import imu_sample

(CMD_ACTIVE, CMD_LANDED, CMD_BODY_RATE, CMD_YAWSPEED_FF, CMD_THRUST, CMD_THR_MDL_FAC,
 CMD_YAW_W, CMD_K_TILT, CMD_K_BIAS) = range(9)
N_CMD = 9


@njit(cache=True)
def inner_step(gyro, accel, dt, est, rc, att, alloc, cmd, out):
    """One rate-loop tick (PX4 ``mc_att_control`` + ``mc_rate_control`` +
    ``control_allocator``): attitude estimate, filtered rates, attitude P (or offboard body
    rates), rate PID, allocation -> ``out[0]`` motor commands (0..1)."""
    inner_step_into(gyro, accel, dt, est, rc, att, alloc, cmd, out, np.empty((2, 4)))


@njit(cache=True, inline="always")
def inner_step_into(gyro, accel, dt, est, rc, att, alloc, cmd, out, scratch):
    """:func:`inner_step` with ``scratch`` (2, 4) as work space (no allocation)."""
    q, gyro_bias, rates, acc_ned, acc = est
    gyro_coef, gyro_state, dgyro_coef, dgyro_state, prev_rate, gains, integral = rc
    gain, rate_limit, q_sp, body_rate_sp = att
    mix, sat_pos, sat_neg = alloc
    motors, rate_sp = out
    attitude_predict(q, gyro_bias, rates, acc_ned, acc, gyro, accel, dt, cmd[CMD_K_TILT],
                     cmd[CMD_K_BIAS])
    rate, torque = scratch[0, :3], scratch[1, :3]
    for i in range(3):
        rate[i] = gyro[i] - gyro_bias[i]
    lp2p_apply(gyro_coef, gyro_state, rate, rate)  # element by element: in place is safe
    if cmd[CMD_ACTIVE] == 0.0:
        motors[:] = 0.0
        integral[:] = 0.0
        return
    if cmd[CMD_BODY_RATE] != 0.0:
        for i in range(3):
            rate_sp[i] = body_rate_sp[i]
    else:
        attitude_rate_setpoint_into(q, q_sp, cmd[CMD_YAWSPEED_FF], gain, cmd[CMD_YAW_W],
                                    rate_limit, rate_sp)
    rate_update(rate, rate_sp, dt, cmd[CMD_LANDED] != 0.0, dgyro_coef, dgyro_state, prev_rate,
                gains, integral, sat_pos, sat_neg, torque)
    allocate_into(mix, torque, cmd[CMD_THRUST], sat_pos, sat_neg, motors)
    thrust_curve_inverse_into(motors, cmd[CMD_THR_MDL_FAC], motors)


@njit(cache=True, inline="always")
def inner_tick(x, v_prev, dt_imu, gravity, omega_max, omega_ref, imu, est, rc, att, alloc,
               cmd, out, work):
    """One rate-loop tick on the true state ``x``: an IMU sample (Δv/Δt specific force, bias
    walks, white noise), :func:`inner_step_into`, the motor reference ``omega_ref``.

    ``work`` (6, 4) is the scratch; the caller checks the IMU noise block is not spent."""
    noise, index, gains, gyro_bias, accel_bias = imu
    f, w, gyro, accel = work[0, :3], work[1, :3], work[2, :3], work[3, :3]
    # specific force as an IMU integrates it: Δv/Δt − g, in FRD
    a0 = (x[3] - v_prev[0]) / dt_imu
    a1 = (x[4] - v_prev[1]) / dt_imu
    a2 = (x[5] - v_prev[2]) / dt_imu - gravity
    for i in range(3):
        v_prev[i] = x[3 + i]
        w[i] = x[10 + i]
    R = quat_to_dcm_t(x[6:10])
    for i in range(3):
        f[i] = R[0][i] * a0 + R[1][i] * a1 + R[2][i] * a2
    imu_sample(noise, index, gains, gyro_bias, accel_bias, w, f, gyro, accel)
    inner_step_into(gyro, accel, dt_imu, est, rc, att, alloc, cmd, out, work[4:6])
    motors = out[0]
    for i in range(4):
        omega_ref[i] = motors[i] * omega_max


@njit(cache=True)
def advance(tick, end, inner_period, dt, body, v_prev, gravity, omega_max, imu, est, rc, att,
            alloc, cmd, out):
    """Advance from ``tick`` to ``end``: at every ``inner_period``-th tick
    :func:`inner_tick` (IMU sample, :func:`inner_step`), then one RK4 step at every tick
    with the motor reference held.

    ``body = (x, omega_ref, kernel_params, f_ext, tau_ext, wind)`` is updated in place.
    Returns ``(tick reached, on_ground)`` with ``on_ground`` -1 if no step was taken; the
    stretch stops early (tick < end) when the IMU noise blocks need refilling. Two
    allocations per call (the work spaces), none per tick.
    """
    x, omega_ref, prm, f_ext, tau_ext, wind = body
    noise, index = imu[0], imu[1]
    on_ground = -1
    dt_imu = inner_period * dt
    rk4_work, tick_work = np.empty((5, x.shape[0])), np.empty((6, 4))
    while tick < end:
        if tick % inner_period == 0:
            if index[0] >= noise.shape[1]:
                break
            inner_tick(x, v_prev, dt_imu, gravity, omega_max, omega_ref, imu, est, rc, att,
                       alloc, cmd, out, tick_work)
        og = rk4_inplace(x, omega_ref, prm, f_ext, tau_ext, wind, dt, rk4_work)
        on_ground = 1 if og else 0
        tick += 1
    return tick, on_ground


# ---- the batched vehicle (fcu_sim.batch) ------------------------------------------------
# One member's position loop and vision path, in compiled code, over the same functions the
# Python face runs (Autopilot.outer_update, Estimator.fuse_position, PositionSensor.poll).

SP_COLS = 11  # a set-point row: position (3), velocity (3), acceleration (3), yaw, yawspeed
EV_MASK_X, EV_MASK_Y, EV_MASK_Z, EV_YAW_ON, EV_VAR, EV_POS_STD, EV_YAW_STD = range(7)
STATUS_DONE, STATUS_VISION_REFILL, STATUS_IMU_REFILL = range(3)


@njit(cache=True, inline="always")
def vision_poll(xb, noise, vidx, pend, npend, ev, q_est, yaw_aligned, x_kf, P):
    """A vision poll at a capture tick (:meth:`PositionSensor.poll` with a latency of
    ``pend.shape[0]`` capture periods) and the fusion of the delivered fix
    (:meth:`Estimator.fuse_position`, source 'vision'). The caller checks ``vidx`` < block."""
    i = vidx[0]
    yaw = quat_to_euler(xb[6:10])[2]
    std = ev[EV_POS_STD]
    s = (xb[0] + std * noise[i, 0], xb[1] + std * noise[i, 1], xb[2] + std * noise[i, 2],
         yaw + ev[EV_YAW_STD] * noise[i, 3])
    vidx[0] = i + 1
    delivered, s = _vision_delay(pend, npend, s)
    if not delivered:
        return
    if ev[EV_YAW_ON] != 0.0 and math.isfinite(s[3]):  # Estimator.fuse_yaw
        gain = min(1.0, 2.0 * 0.02) if yaw_aligned[0] != 0.0 else 1.0
        yaw_pull(q_est, s[3], gain)
        yaw_aligned[0] = 1.0
    mask = (ev[EV_MASK_X] != 0.0, ev[EV_MASK_Y] != 0.0, ev[EV_MASK_Z] != 0.0)
    position_fuse_t(x_kf, P, (s[0], s[1], s[2]), mask, ev[EV_VAR])


@njit(cache=True, inline="always")
def _vision_delay(pend, npend, s):
    """Queue the capture ``s`` (x, y, z, yaw) behind ``pend.shape[0]`` capture periods of
    latency: ``(True, the fix delivered now)``, or ``(False, s)`` while the first fixes are
    still in flight."""
    d = pend.shape[0]
    if d == 0:
        return True, s
    if npend[0] < d:
        row = pend[npend[0]]
        row[0], row[1], row[2], row[3] = s
        npend[0] += 1
        return False, s
    out = (pend[0, 0], pend[0, 1], pend[0, 2], pend[0, 3])
    for j in range(d - 1):
        for c in range(4):
            pend[j, c] = pend[j + 1, c]
    last = pend[d - 1]
    last[0], last[1], last[2], last[3] = s
    return True, out


@njit(cache=True, inline="always")
def position_step(sp, outer_dt, est, kf, pc, att, rc, cmd):
    """One position-loop tick of :meth:`Autopilot.outer_update` in OFFBOARD with the
    trajectory set-point row ``sp`` (:data:`SP_COLS`): position prediction, the velocity
    derivative filter, the position control, the thrust -> attitude set-point.

    ``kf = (x, P, F, B, Q)``, ``pc = (prev_vel, lpf_alpha[1], lpf_state, gains (4, 3) =
    Kp, Kv, Ki, Kd, limits, vel_int)``. Returns False when the thrust is not finite (the
    vehicle goes idle, as the Python face does). No allocation."""
    q, _, _, acc_ned, acc = est
    x, P, F, B, Q = kf
    prev_vel, alpha, lpf_state, g, limits, vel_int = pc
    if acc[3] != 0.0:
        position_predict(x, P, F, B, Q, acc, acc_ned)
    vel = x[:, 1]
    derivative_lp1p_update(vel, prev_vel, alpha[0], lpf_state, outer_dt)
    dt = min(max(outer_dt, 0.002), 0.04)  # PX4 clamps dt to 2-40 ms
    thr, _, _ = position_control_step(sp[0:3], sp[3:6], sp[6:9], x[:, 0], vel, lpf_state[:3],
                                      dt, g[0], g[1], g[2], g[3], limits, vel_int)
    q_sp = att[2]
    if not thrust_finite(thr):  # Autopilot._go_idle
        cmd[CMD_ACTIVE] = 0.0
        cmd[CMD_THRUST] = 0.0
        vel_int[:] = 0.0
        rc[6][:] = 0.0
        q_sp[:] = q
        return False
    yaw_sp = sp[9] if math.isfinite(sp[9]) else quat_to_euler(q)[2]
    q_d, thrust = thrust_to_attitude_t(thr[0], thr[1], thr[2], yaw_sp)
    q_sp[0], q_sp[1], q_sp[2], q_sp[3] = q_d
    cmd[CMD_ACTIVE] = 1.0
    cmd[CMD_THRUST] = thrust
    cmd[CMD_YAWSPEED_FF] = sp[10]
    return True


@njit(cache=True)
def fly_block(b, k0, k1, tick, end, on_ground, status, periods, dt, gravity, omega_max, body,
              v_prev, imu, est, rc, att, alloc, cmd, out, kf, pc, vision, stream, sp0,
              sp_timing):
    """Members ``k0 .. k1 - 1`` (lanes 0.. of body block ``b``) from ``tick`` to ``end``,
    tick by tick: each member's events with the Python face's functions (vision poll and
    fusion at the capture ticks, the position loop at the outer ticks with the set-point
    delivered last, :func:`inner_tick` at the rate-loop ticks), then one RK4 step of the
    whole block (:func:`rk4_lanes`, vectorised across the members).

    The block stops before a tick where a member needs a noise block (its ``status``
    says which, the others' ``STATUS_DONE``). Returns the tick reached."""
    inner_p, outer_p, vis_p = periods[0], periods[1], periods[2]
    sp_start, sp_period, sp_delay = sp_timing[0], sp_timing[1], sp_timing[2]
    xb, refb, prmb, feb, teb, windb = (body[0][b], body[1][b], body[2][b], body[3][b],
                                       body[4][b], body[5][b])
    n = k1 - k0
    rk4_work, tick_work = np.empty((5, xb.shape[0])), np.empty((6, 4))
    og = np.full(n, -1, dtype=np.int64)
    # the members' views below are taken at every event tick: from borrowed arrays they
    # cost no reference counting (fcu_sim.borrow); the arguments outlive this call
    xv, refv, tick_work = borrow(xb), borrow(refb), borrow(tick_work)
    v_prev, cmd, stream, sp0 = borrow(v_prev), borrow(cmd), borrow(stream), borrow(sp0)
    imu = (borrow(imu[0]), borrow(imu[1]), borrow(imu[2]), borrow(imu[3]), borrow(imu[4]))
    est = (borrow(est[0]), borrow(est[1]), borrow(est[2]), borrow(est[3]), borrow(est[4]))
    rc = (borrow(rc[0]), borrow(rc[1]), borrow(rc[2]), borrow(rc[3]), borrow(rc[4]),
          borrow(rc[5]), borrow(rc[6]))
    att = (borrow(att[0]), borrow(att[1]), borrow(att[2]), borrow(att[3]))
    alloc = (borrow(alloc[0]), borrow(alloc[1]), borrow(alloc[2]))
    out = (borrow(out[0]), borrow(out[1]))
    kf = (borrow(kf[0]), borrow(kf[1]), borrow(kf[2]), borrow(kf[3]), borrow(kf[4]))
    pc = (borrow(pc[0]), borrow(pc[1]), borrow(pc[2]), borrow(pc[3]), borrow(pc[4]),
          borrow(pc[5]))
    vision = (borrow(vision[0]), borrow(vision[1]), borrow(vision[2]), borrow(vision[3]),
              borrow(vision[4]), borrow(vision[5]))
    dt_imu = inner_p * dt
    vidx, vblock, iidx, iblock = vision[1], vision[0].shape[1], imu[1], imu[0].shape[2]
    for k in range(k0, k1):
        status[k] = STATUS_DONE
    while tick < end:
        vis, outer, inner = tick % vis_p == 0, tick % outer_p == 0, tick % inner_p == 0
        if vis or inner:  # a noise block to refill first: stop before this tick
            stop = False
            for k in range(k0, k1):
                if vis and vidx[k, 0] >= vblock:
                    status[k] = STATUS_VISION_REFILL
                    stop = True
                elif inner and iidx[k, 0] >= iblock:
                    status[k] = STATUS_IMU_REFILL
                    stop = True
            if stop:
                break
        if vis or outer or inner:
            for k in range(k0, k1):
                x = xv[k - k0::LANES]  # the member's state (17,), a view of its lane
                es = (est[0][k], est[1][k], est[2][k], est[3][k], est[4][k])
                if vis:
                    vision_poll(x, vision[0][k], vision[1][k], vision[2][k], vision[3][k],
                                vision[4][k], es[0], vision[5][k], kf[0][k], kf[1][k])
                r = (rc[0][k], rc[1][k], rc[2][k], rc[3][k], rc[4][k], rc[5][k], rc[6][k])
                a = (att[0][k], att[1][k], att[2][k], att[3][k])
                if outer:
                    since = tick - sp_start - sp_delay
                    sp = sp0[k]
                    if since >= 0 and stream.shape[1] > 0:
                        sp = stream[k][min(since // sp_period, stream.shape[1] - 1)]
                    f = (kf[0][k], kf[1][k], kf[2][k], kf[3][k], kf[4][k])
                    p = (pc[0][k], pc[1][k], pc[2][k], pc[3][k], pc[4][k], pc[5][k])
                    position_step(sp, outer_p * dt, es, f, p, a, r, cmd[k])
                if inner:
                    im = (imu[0][k], imu[1][k], imu[2][k], imu[3][k], imu[4][k])
                    al = (alloc[0][k], alloc[1][k], alloc[2][k])
                    o = (out[0][k], out[1][k])
                    inner_tick(x, v_prev[k], dt_imu, gravity[k], omega_max[k],
                               refv[k - k0::LANES], im, es, r, a, al, cmd[k], o, tick_work)
        nxt = min(end, (tick // vis_p + 1) * vis_p, (tick // outer_p + 1) * outer_p,
                  (tick // inner_p + 1) * inner_p)
        while tick < nxt:  # no event before nxt
            rk4_lanes(xb, refb, prmb, feb, teb, windb, dt, rk4_work, og)
            tick += 1
    if og[0] >= 0:
        for k in range(k0, k1):
            on_ground[k, 0] = og[k - k0]
    return tick


@njit(parallel=True, cache=True)
def fly_batch(ticks, end, on_ground, status, periods, dt, gravity, omega_max, body, v_prev,
              imu, est, rc, att, alloc, cmd, out, kf, pc, vision, stream, sp0, sp_timing,
              active):
    """:func:`fly_block` for every body block ``b`` with ``active[b]``, in parallel over
    the cores (numba ``prange``). The body arrays are blocks of :data:`LANES` members,
    member innermost (``body[0]`` (B, 17 LANES), ...); every other array has the member as
    its first axis, ``gravity`` and ``omega_max`` too. Updates ``ticks`` (per block) and
    ``status`` (per member)."""
    n = gravity.shape[0]
    for b in prange(ticks.shape[0]):
        if not active[b]:
            continue
        k0 = b * LANES
        ticks[b] = fly_block(b, k0, min(n, k0 + LANES), ticks[b], end, on_ground, status,
                             periods, dt, gravity, omega_max, body, v_prev, imu, est, rc, att,
                             alloc, cmd, out, kf, pc, vision, stream, sp0, sp_timing)

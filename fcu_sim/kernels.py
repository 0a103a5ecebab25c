"""The compiled vehicle step: the rate-loop cascade and the physics advanced tick by tick in
nopython code between two Python-visible events.

One implementation of the cascade: :meth:`fcu_sim.autopilot.Autopilot.inner_update` calls
:func:`inner_step` for one IMU sample, and the harness calls :func:`advance` for a stretch
of physics ticks (the IMU samples at the rate-loop period, the attitude estimate, the gyro
and D-term filters, the attitude P and rate PID, the allocation, the motor curve and RK4).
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

import numpy as np
from numba import njit

from fcu_sim.control.allocation import allocate_with_priorities, thrust_curve_inverse
from fcu_sim.control.attitude import attitude_rate_setpoint
from fcu_sim.control.filters import lp2p_apply
from fcu_sim.control.rate import rate_update
from fcu_sim.estimator import attitude_predict
from fcu_sim.physics.quadrotor import rk4_inplace
from fcu_sim.physics.rotation import quat_to_dcm
from fcu_sim.physics.sensors import imu_sample

(CMD_ACTIVE, CMD_LANDED, CMD_BODY_RATE, CMD_YAWSPEED_FF, CMD_THRUST, CMD_THR_MDL_FAC,
 CMD_YAW_W, CMD_K_TILT, CMD_K_BIAS) = range(9)
N_CMD = 9


@njit(cache=True)
def inner_step(gyro, accel, dt, est, rc, att, alloc, cmd, out):
    """One rate-loop tick (PX4 ``mc_att_control`` + ``mc_rate_control`` +
    ``control_allocator``): attitude estimate, filtered rates, attitude P (or offboard body
    rates), rate PID, allocation -> ``out[0]`` motor commands (0..1)."""
    q, gyro_bias, rates, acc_ned, acc = est
    gyro_coef, gyro_state, dgyro_coef, dgyro_state, prev_rate, gains, integral = rc
    gain, rate_limit, q_sp, body_rate_sp = att
    mix, sat_pos, sat_neg = alloc
    motors, rate_sp_out = out
    attitude_predict(q, gyro_bias, rates, acc_ned, acc, gyro, accel, dt, cmd[CMD_K_TILT],
                     cmd[CMD_K_BIAS])
    rate = gyro - gyro_bias
    lp2p_apply(gyro_coef, gyro_state, gyro - gyro_bias, rate)
    if cmd[CMD_ACTIVE] == 0.0:
        motors[:] = 0.0
        integral[:] = 0.0
        return
    if cmd[CMD_BODY_RATE] != 0.0:
        rate_sp = body_rate_sp.copy()
    else:
        rate_sp = attitude_rate_setpoint(q, q_sp, cmd[CMD_YAWSPEED_FF], gain, cmd[CMD_YAW_W],
                                         rate_limit)
    rate_sp_out[:] = rate_sp
    torque = rate_sp.copy()
    rate_update(rate, rate_sp, dt, cmd[CMD_LANDED] != 0.0, dgyro_coef, dgyro_state, prev_rate,
                gains, integral, sat_pos, sat_neg, torque)
    u = allocate_with_priorities(mix, torque, cmd[CMD_THRUST], sat_pos, sat_neg)
    motors[:] = thrust_curve_inverse(u, cmd[CMD_THR_MDL_FAC])


@njit(cache=True)
def advance(tick, end, inner_period, dt, body, v_prev, gravity, omega_max, imu, est, rc, att,
            alloc, cmd, out):
    """Advance from ``tick`` to ``end``: at every ``inner_period``-th tick an IMU sample
    (Δv/Δt specific force, bias walks, white noise) and :func:`inner_step`, then one RK4
    step at every tick with the motor reference held.

    ``body = (x, omega_ref, kernel_params, f_ext, tau_ext, wind)`` is updated in place.
    Returns ``(tick reached, on_ground)`` with ``on_ground`` -1 if no step was taken; the
    stretch stops early (tick < end) when the IMU noise blocks need refilling.
    """
    x, omega_ref, prm, f_ext, tau_ext, wind = body
    noise, index, gains, gyro_bias, accel_bias = imu
    motors = out[0]
    on_ground = -1
    dt_imu = inner_period * dt
    a = v_prev.copy()
    f = v_prev.copy()
    w = v_prev.copy()
    gyro = v_prev.copy()
    accel = v_prev.copy()
    work = np.empty((5, x.shape[0]))
    while tick < end:
        if tick % inner_period == 0:
            if index[0] >= noise.shape[1]:
                break
            # specific force as an IMU integrates it: Δv/Δt − g, in FRD
            for i in range(3):
                a[i] = (x[3 + i] - v_prev[i]) / dt_imu
                v_prev[i] = x[3 + i]
                w[i] = x[10 + i]
            a[2] -= gravity
            R = quat_to_dcm(x[6:10])
            for i in range(3):
                f[i] = R[0, i] * a[0] + R[1, i] * a[1] + R[2, i] * a[2]
            imu_sample(noise, index, gains, gyro_bias, accel_bias, w, f, gyro, accel)
            inner_step(gyro, accel, dt_imu, est, rc, att, alloc, cmd, out)
            for i in range(4):
                omega_ref[i] = motors[i] * omega_max
        og = rk4_inplace(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work)
        on_ground = 1 if og else 0
        tick += 1
    return tick, on_ground

"""Packing simulations into a :class:`fcu_sim.batch.Batch`: one member's kernel arrays
(:func:`member_state`), stacked with the member as first axis (:func:`stack`), and the
body arrays in blocks of :data:`~fcu_sim.physics.quadrotor.LANES` members, member
innermost (:func:`to_blocks`, :func:`from_blocks`), the layout the vectorised RK4 runs on."""

from __future__ import annotations

import numpy as np

from fcu_sim import kalman
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.estimator import EV_HPOS, EV_VPOS, EV_YAW
from fcu_sim.harness import Simulation
from fcu_sim.physics.quadrotor import LANES
from fcu_sim.physics.sensors import PositionSensor


def to_blocks(a: np.ndarray) -> np.ndarray:
    """(N, r) member rows -> (B, r LANES) blocks: member ``k`` is lane ``k % LANES`` of
    block ``k // LANES``, row ``i`` of a lane at ``i * LANES + lane`` (padding lanes 0)."""
    n, r = a.shape
    nb = -(-n // LANES)
    out = np.zeros((nb * LANES, r))
    out[:n] = a
    return np.ascontiguousarray(out.reshape(nb, LANES, r).transpose(0, 2, 1).reshape(nb, -1))


def from_blocks(blocks: np.ndarray, n: int) -> np.ndarray:
    """The inverse of :func:`to_blocks`: (N, r) rows (a copy)."""
    nb = blocks.shape[0]
    r = blocks.shape[1] // LANES
    return blocks.reshape(nb, r, LANES).transpose(0, 2, 1).reshape(nb * LANES, r)[:n].copy()


def sp_row(sp: TrajectorySetpoint) -> np.ndarray:
    return np.concatenate([sp.position, sp.velocity, sp.acceleration, [sp.yaw, sp.yawspeed]])


def vision_lag(sensor: PositionSensor, vis_period: int, dt: float) -> int:
    """Capture periods between a fix's capture and the poll that delivers it."""
    lag = 0
    while sensor.p.latency > lag * vis_period * dt + 1e-12:
        lag += 1
    return lag


def member_state(sim: Simulation, where: str) -> dict:
    """The arrays of one member, as the kernels take them (copies)."""
    ap, est, params = sim.autopilot, sim.autopilot.estimator, sim.params
    bits = int(params["EKF2_EV_CTRL"])
    if not bits & (EV_HPOS | EV_VPOS):
        raise ValueError(f"{where}: EKF2_EV_CTRL = {bits}: the batch fuses vision positions "
                         "only (set bit 1 or 2); GPS-aided vehicles need the full harness")
    if sim._link:
        raise ValueError(f"{where}: set-points still in the link; remove the stream and run "
                         f"{sim.setpoint_delay:g} s before packing")
    pcon = ap.position_control
    if pcon._version != params.version:
        pcon._reload()
    outer_dt = 1.0 / ap.outer_hz
    F, B = kalman.transition(outer_dt)
    Q = kalman.process_noise(outer_dt, params["EKF2_ACC_NOISE"], 1e-3)
    limits = pcon._limits.copy()
    limits[7] = pcon.tilt_max
    vis = sim.vision
    lag = vision_lag(vis, sim._vis_period, sim.dt)
    if len(vis._queue) > lag:
        raise ValueError(f"{where}: {len(vis._queue)} vision fixes in flight, more than "
                         f"the latency allows ({lag})")
    pend = np.zeros((lag, 4))
    for j, (_, s) in enumerate(vis._queue):
        pend[j, :3], pend[j, 3] = s.position, s.yaw
    noise = np.zeros((PositionSensor.BLOCK, 4))
    vidx = PositionSensor.BLOCK  # empty: the first poll draws a block
    if len(vis._noise) == PositionSensor.BLOCK:
        noise[:], vidx = vis._noise, vis._i
    ev = np.array([bits & EV_HPOS, bits & EV_HPOS, bits & EV_VPOS, bits & EV_YAW,
                   params["EKF2_EVP_NOISE"] ** 2, vis.p.position_std, vis.p.yaw_std], float)
    ev[:4] = ev[:4] != 0
    b, imu = sim.body, sim.imu
    est_t, rc, att, alloc, cmd, out = ap.kernel_args()
    return {
        "body": (b.x, sim._omega_ref, b.params.kernel_params, b.f_ext, b.tau_ext, b.wind),
        "v_prev": sim._v_prev_imu,
        "imu": (imu.noise, imu.index, imu.gains, imu.gyro_bias, imu.accel_bias),
        "est": est_t, "rc": rc, "att": att, "alloc": alloc, "cmd": cmd, "out": out,
        "kf": (est.x, est.P, F, B, Q),
        "pc": (ap._prev_vel, np.array([ap.vel_dot_lpf.alpha]), ap.vel_dot_lpf.state,
               np.array([pcon.Kp, pcon.Kv, pcon.Ki, pcon.Kd]), limits, pcon.vel_int),
        "vision": (noise, np.array([vidx], dtype=np.int64), pend,
                   np.array([len(vis._queue)], dtype=np.int64), ev,
                   np.array([float(est.status.yaw_aligned)])),
    }


def stack(members: list[dict], group: str, index: int | None = None) -> np.ndarray:
    arrays = [m[group] if index is None else m[group][index] for m in members]
    shapes = {np.shape(a) for a in arrays}
    if len(shapes) > 1:
        name = group if index is None else f"{group}[{index}]"
        raise ValueError(f"Batch: the members' {name} arrays differ in shape {sorted(shapes)}: "
                         "a batch holds one airframe type and one set of loop rates")
    out = np.ascontiguousarray(np.stack([np.asarray(a) for a in arrays]))
    if out.dtype.kind == "f":
        bad = ~np.isfinite(out.reshape(len(arrays), -1)).all(axis=1)
        # NaN is meaningful in a few state slots (yaw feed-forward "not set")
        if group not in ("cmd",) and bad.any():
            k = int(np.flatnonzero(bad)[0])
            name = group if index is None else f"{group}[{index}]"
            raise ValueError(f"Batch: member {k}: {name} has non-finite values")
    return out



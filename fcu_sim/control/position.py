"""Position and velocity control to a thrust vector (PX4 ``PositionControl.cpp``).

.. math::

    v_{sp} = v_{ff} + K_p \\odot (p_{sp} - p), \\qquad
    a_{sp} = a_{ff} + K_v \\odot e_v + I - K_d \\odot \\dot v

NaN set-point components are "not set" (PX4 semantics): a NaN position component drops
the P term on that axis, a NaN velocity leaves only what the position gives, a NaN
acceleration adds nothing. The thrust vector follows from ``a_sp`` with the tilt limit and
vertical priority, and the integrator has PX4's anti-windup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from learnfly.px4 import ParamStore

G = 9.81


@dataclass
class TrajectorySetpoint:
    """PX4 ``trajectory_setpoint``: NED position, velocity, acceleration; NaN = not set."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: float = math.nan
    yawspeed: float = math.nan

    @staticmethod
    def empty() -> TrajectorySetpoint:
        nan3 = np.full(3, math.nan)
        return TrajectorySetpoint(nan3.copy(), nan3.copy(), nan3.copy())

    @staticmethod
    def hold(position: np.ndarray, yaw: float) -> TrajectorySetpoint:
        sp = TrajectorySetpoint.empty()
        sp.position = np.array(position, dtype=float)
        sp.yaw = yaw
        return sp

    def is_valid(self) -> bool:
        """At least one of position, velocity, acceleration is set on every axis."""
        return bool(
            np.all(np.isfinite(self.position) | np.isfinite(self.velocity)
                   | np.isfinite(self.acceleration))
        )


class PositionControl:
    """Stepped position/velocity controller. ``update`` returns the NED thrust vector
    (normalised, negative z is up) and whether the output is usable."""

    def __init__(self, params: ParamStore):
        self.params = params
        self._version = -1
        self.vel_int = np.zeros(3)
        self.vel_sp = np.zeros(3)
        self.acc_sp = np.zeros(3)
        self.thr_sp = np.zeros(3)
        self._reload()

    def _reload(self) -> None:
        p = self.params
        self.Kp = np.array([p["MPC_XY_P"], p["MPC_XY_P"], p["MPC_Z_P"]])
        self.Kv = np.array([p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"]])
        self.Ki = np.array([p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_Z_VEL_I_ACC"]])
        self.Kd = np.array([p["MPC_XY_VEL_D_ACC"], p["MPC_XY_VEL_D_ACC"], p["MPC_Z_VEL_D_ACC"]])
        self.vel_max_xy = p["MPC_XY_VEL_MAX"]
        self.vel_max_up = p["MPC_Z_VEL_MAX_UP"]
        self.vel_max_dn = p["MPC_Z_VEL_MAX_DN"]
        self.thr_hover = p["MPC_THR_HOVER"]
        self.thr_min = p["MPC_THR_MIN"]
        self.thr_max = p["MPC_THR_MAX"]
        self.thr_xy_marg = p["MPC_THR_XY_MARG"]
        self.tilt_max = math.radians(p["MPC_TILTMAX_AIR"])
        self._limits = np.array([self.vel_max_xy, self.vel_max_up, self.vel_max_dn,
                                 self.thr_hover, self.thr_min, self.thr_max, self.thr_xy_marg,
                                 self.tilt_max])
        self._version = p.version

    def reset_integral(self) -> None:
        self.vel_int[:] = 0.0

    def update(
        self,
        sp: TrajectorySetpoint,
        pos: np.ndarray,
        vel: np.ndarray,
        vel_dot: np.ndarray,
        dt: float,
        tilt_max: float | None = None,
    ) -> tuple[np.ndarray, bool]:
        if self._version != self.params.version:
            self._reload()
        dt = min(max(dt, 0.002), 0.04)  # PX4 clamps dt to 2-40 ms
        limits = self._limits
        limits[7] = self.tilt_max if tilt_max is None else tilt_max
        thr_sp, self.vel_sp, self.acc_sp, ok = position_control_checked(
            sp.position, sp.velocity, sp.acceleration, pos, vel, vel_dot, dt,
            self.Kp, self.Kv, self.Ki, self.Kd, limits, self.vel_int)
        self.thr_sp = thr_sp
        return thr_sp, ok


@njit(cache=True)
def position_control_checked(p_sp, v_sp_ff, a_sp_ff, pos, vel, vel_dot, dt, Kp, Kv, Ki, Kd,
                             limits, vel_int):
    """:func:`position_control_step` and whether its thrust vector is finite."""
    thr_sp, vel_sp, acc_sp = position_control_step(p_sp, v_sp_ff, a_sp_ff, pos, vel, vel_dot, dt,
                                                   Kp, Kv, Ki, Kd, limits, vel_int)
    ok = math.isfinite(thr_sp[0]) and math.isfinite(thr_sp[1]) and math.isfinite(thr_sp[2])
    return thr_sp, vel_sp, acc_sp, ok


@njit(cache=True)
def position_control_step(p_sp, v_sp_ff, a_sp_ff, pos, vel, vel_dot, dt, Kp, Kv, Ki, Kd,
                          limits, vel_int):
    """One PX4 position + velocity control step; updates ``vel_int`` in place.

    ``limits`` = (XY_VEL_MAX, Z_VEL_MAX_UP, Z_VEL_MAX_DN, THR_HOVER, THR_MIN, THR_MAX,
    THR_XY_MARG, tilt_max [rad]). Returns ``(thr_sp, vel_sp, acc_sp)``.
    """
    vel_max_xy, vel_max_up, vel_max_dn, thr_hover, thr_min, thr_max, thr_xy_marg, tilt = limits
    # --- position P: v_sp = v_ff + Kp (p_sp - p); NaN components are "not set"
    vel_sp_pos = np.where(np.isfinite(p_sp), (p_sp - pos) * Kp, 0.0)
    vel_ff = np.where(np.isfinite(v_sp_ff), v_sp_ff, 0.0)
    has_vel = np.isfinite(p_sp) | np.isfinite(v_sp_ff)
    vel_sp = vel_sp_pos + vel_ff
    vel_sp[:2] = _constrain_xy(vel_sp_pos[:2], vel_ff[:2], vel_max_xy)  # P has priority
    vel_sp[2] = min(max(vel_sp[2], -vel_max_up), vel_max_dn)
    vel_sp = np.where(has_vel, vel_sp, np.nan)
    # --- velocity PID, D on the measured acceleration
    vel_error = np.where(has_vel, vel_sp - vel, 0.0)
    acc_fb = np.where(has_vel, Kv * vel_error + vel_int - Kd * vel_dot, 0.0)
    acc_sp = acc_fb + np.where(np.isfinite(a_sp_ff), a_sp_ff, 0.0)
    # --- acceleration -> thrust vector: decoupled, tilt-limited
    body_z = np.array([-acc_sp[0], -acc_sp[1], G])
    body_z = _limit_tilt(body_z / math.sqrt(body_z @ body_z), tilt)
    collective = (acc_sp[2] * (thr_hover / G) - thr_hover) / body_z[2]
    thr_sp = body_z * min(collective, -thr_min)
    # --- vertical anti-windup: stop integrating when thrust is at a limit
    if (thr_sp[2] >= -thr_min and vel_error[2] >= 0.0) or (
        thr_sp[2] <= -thr_max and vel_error[2] <= 0.0
    ):
        vel_error[2] = 0.0
    # --- vertical priority with a horizontal margin
    thr_xy_norm = math.sqrt(thr_sp[0] ** 2 + thr_sp[1] ** 2)
    allocated_xy = min(thr_xy_norm, thr_xy_marg)
    thr_sp[2] = max(thr_sp[2], -math.sqrt(max(thr_max**2 - allocated_xy**2, 0.0)))
    thr_max_xy = math.sqrt(max(thr_max**2 - thr_sp[2] ** 2, 0.0))
    if thr_xy_norm > thr_max_xy:
        thr_sp[:2] = thr_sp[:2] / thr_xy_norm * thr_max_xy
    # --- horizontal tracking anti-windup (PX4: e' = e - 2/Kp_v (a_sp - a_produced))
    acc_produced_xy = thr_sp[:2] * (G / thr_hover)
    if acc_sp[:2] @ acc_sp[:2] > acc_produced_xy @ acc_produced_xy:
        vel_error[:2] -= (2.0 / Kv[0]) * (acc_sp[:2] - acc_produced_xy)
    vel_int += vel_error * Ki * dt
    vel_int[2] = min(max(vel_int[2], -G), G)
    return thr_sp, vel_sp, acc_sp


@njit(cache=True)
def _constrain_xy(v0: np.ndarray, v1: np.ndarray, max_norm: float) -> np.ndarray:
    """``v0 + v1`` limited to ``max_norm``, giving ``v0`` priority (PX4 ``constrainXY``)."""
    total = v0 + v1
    if math.sqrt(total @ total) <= max_norm:
        return total
    n0 = math.sqrt(v0 @ v0)
    if n0 >= max_norm:
        return v0 / n0 * max_norm
    a = v1 @ v1
    if a < 1e-18:
        return v0
    # largest s in [0, 1] with |v0 + s v1| = max_norm
    b = 2.0 * (v0 @ v1)
    c = v0 @ v0 - max_norm**2
    s = (-b + math.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a)
    return v0 + s * v1


@njit(cache=True)
def _limit_tilt(body_unit: np.ndarray, max_angle: float) -> np.ndarray:
    """Rotate ``body_unit`` towards world down-axis (0, 0, 1) until its tilt is at most
    ``max_angle``."""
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

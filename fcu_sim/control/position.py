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

from fcu_sim.blas_order import dot2, dot3
from learnfly.px4 import ParamStore

G = 9.81
_NAN3 = np.full(3, math.nan)  # "not set" (copied, never handed out)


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
        return TrajectorySetpoint(_NAN3.copy(), _NAN3.copy(), _NAN3.copy())

    @staticmethod
    def hold(position: np.ndarray, yaw: float) -> TrajectorySetpoint:
        return TrajectorySetpoint(np.array(position, dtype=float), _NAN3.copy(), _NAN3.copy(),
                                  yaw)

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
        self._vel_sp = self._acc_sp = self._thr_sp = (0.0, 0.0, 0.0)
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

    def update(self, sp: TrajectorySetpoint, pos: np.ndarray, vel: np.ndarray,
               vel_dot: np.ndarray, dt: float, tilt_max: float | None = None
               ) -> tuple[np.ndarray, bool]:
        """One control step: the NED thrust vector and whether it is finite (usable)."""
        thr, ok = self.step(sp, pos, vel, vel_dot, dt, tilt_max)
        return np.array(thr), ok

    def step(self, sp: TrajectorySetpoint, pos: np.ndarray, vel: np.ndarray,
             vel_dot: np.ndarray, dt: float, tilt_max: float | None = None
             ) -> tuple[tuple[float, float, float], bool]:
        """:meth:`update` with the thrust vector as three floats (the autopilot's tick: no
        array crosses from compiled code)."""
        if self._version != self.params.version:
            self._reload()
        dt = min(max(dt, 0.002), 0.04)  # PX4 clamps dt to 2-40 ms
        limits = self._limits
        limits[7] = self.tilt_max if tilt_max is None else tilt_max
        thr, self._vel_sp, self._acc_sp = position_control_step(
            sp.position, sp.velocity, sp.acceleration, pos, vel, vel_dot, dt,
            self.Kp, self.Kv, self.Ki, self.Kd, limits, self.vel_int)
        self._thr_sp = thr
        return thr, math.isfinite(thr[0]) and math.isfinite(thr[1]) and math.isfinite(thr[2])

    @property
    def thr_sp(self) -> np.ndarray:
        """The last thrust vector (NED, normalised)."""
        return np.array(self._thr_sp)

    @property
    def vel_sp(self) -> np.ndarray:
        """The last velocity set-point (NaN on an axis without one)."""
        return np.array(self._vel_sp)

    @property
    def acc_sp(self) -> np.ndarray:
        """The last acceleration set-point."""
        return np.array(self._acc_sp)


@njit(cache=True)
def thrust_finite(thr_sp) -> bool:
    """All three components of the thrust vector are finite."""
    return math.isfinite(thr_sp[0]) and math.isfinite(thr_sp[1]) and math.isfinite(thr_sp[2])


@njit(cache=True, inline="always")
def position_control_step(p_sp, v_sp_ff, a_sp_ff, pos, vel, vel_dot, dt, Kp, Kv, Ki, Kd,
                          limits, vel_int):
    """One PX4 position + velocity control step; updates ``vel_int`` in place.

    ``limits`` = (XY_VEL_MAX, Z_VEL_MAX_UP, Z_VEL_MAX_DN, THR_HOVER, THR_MIN, THR_MAX,
    THR_XY_MARG, tilt_max [rad]). Returns ``(thr_sp, vel_sp, acc_sp)`` as 3-tuples. Scalar
    and allocation-free, operation for operation the former NumPy expressions (same bits).
    """
    vel_max_xy, vel_max_up, vel_max_dn = limits[0], limits[1], limits[2]
    thr_hover, thr_min, thr_max, thr_xy_marg = limits[3], limits[4], limits[5], limits[6]
    # --- position P: v_sp = v_ff + Kp (p_sp - p); NaN components are "not set"
    vp0, vf0, h0 = _velocity_terms(p_sp, v_sp_ff, pos, Kp, 0)
    vp1, vf1, h1 = _velocity_terms(p_sp, v_sp_ff, pos, Kp, 1)
    vp2, vf2, h2 = _velocity_terms(p_sp, v_sp_ff, pos, Kp, 2)
    s0, s1 = _constrain_xy(vp0, vp1, vf0, vf1, vel_max_xy)  # P has priority
    s2 = min(max(vp2 + vf2, -vel_max_up), vel_max_dn)
    vel_sp = (s0 if h0 else math.nan, s1 if h1 else math.nan, s2 if h2 else math.nan)
    # --- velocity PID, D on the measured acceleration
    e0 = vel_sp[0] - vel[0] if h0 else 0.0
    e1 = vel_sp[1] - vel[1] if h1 else 0.0
    e2 = vel_sp[2] - vel[2] if h2 else 0.0
    a0 = _acc_sp(Kv, Kd, vel_int, vel_dot, a_sp_ff, e0, h0, 0)
    a1 = _acc_sp(Kv, Kd, vel_int, vel_dot, a_sp_ff, e1, h1, 1)
    a2 = _acc_sp(Kv, Kd, vel_int, vel_dot, a_sp_ff, e2, h2, 2)
    # --- acceleration -> thrust vector: decoupled, tilt-limited
    n = math.sqrt(dot3(-a0, -a1, G, -a0, -a1, G))
    u0, u1, u2 = _limit_tilt(-a0 / n, -a1 / n, G / n, limits[7])
    collective = min((a2 * (thr_hover / G) - thr_hover) / u2, -thr_min)
    t0, t1, t2 = u0 * collective, u1 * collective, u2 * collective
    # --- vertical anti-windup: stop integrating when thrust is at a limit
    if (t2 >= -thr_min and e2 >= 0.0) or (t2 <= -thr_max and e2 <= 0.0):
        e2 = 0.0
    # --- vertical priority with a horizontal margin
    thr_xy_norm = math.sqrt(t0**2 + t1**2)
    allocated_xy = min(thr_xy_norm, thr_xy_marg)
    t2 = max(t2, -math.sqrt(max(thr_max**2 - allocated_xy**2, 0.0)))
    thr_max_xy = math.sqrt(max(thr_max**2 - t2**2, 0.0))
    if thr_xy_norm > thr_max_xy:
        t0, t1 = t0 / thr_xy_norm * thr_max_xy, t1 / thr_xy_norm * thr_max_xy
    # --- horizontal tracking anti-windup (PX4: e' = e - 2/Kp_v (a_sp - a_produced))
    g_hover = G / thr_hover
    p0, p1 = t0 * g_hover, t1 * g_hover
    if dot2(a0, a1, a0, a1) > dot2(p0, p1, p0, p1):
        k = 2.0 / Kv[0]
        e0, e1 = e0 - k * (a0 - p0), e1 - k * (a1 - p1)
    vel_int[0] = vel_int[0] + e0 * Ki[0] * dt
    vel_int[1] = vel_int[1] + e1 * Ki[1] * dt
    vel_int[2] = min(max(vel_int[2] + e2 * Ki[2] * dt, -G), G)
    return (t0, t1, t2), vel_sp, (a0, a1, a2)


@njit(cache=True)
def _velocity_terms(p_sp, v_sp_ff, pos, Kp, i):
    """Axis ``i``: the position P term, the velocity feed-forward (0 if not set) and
    whether the axis has a velocity set-point."""
    p_set, v_set = math.isfinite(p_sp[i]), math.isfinite(v_sp_ff[i])
    vp = (p_sp[i] - pos[i]) * Kp[i] if p_set else 0.0
    return vp, v_sp_ff[i] if v_set else 0.0, p_set or v_set


@njit(cache=True)
def _acc_sp(Kv, Kd, vel_int, vel_dot, a_sp_ff, e, has_vel, i):
    """Axis ``i``: ``Kv e + I - Kd v_dot`` (0 without a velocity set-point) plus the
    acceleration feed-forward (0 if not set)."""
    fb = Kv[i] * e + vel_int[i] - Kd[i] * vel_dot[i] if has_vel else 0.0
    return fb + (a_sp_ff[i] if math.isfinite(a_sp_ff[i]) else 0.0)


@njit(cache=True)
def _constrain_xy(a0, a1, b0, b1, max_norm):
    """``a + b`` (2-vectors) limited to ``max_norm``, giving ``a`` priority (PX4
    ``constrainXY``)."""
    t0, t1 = a0 + b0, a1 + b1
    if math.sqrt(dot2(t0, t1, t0, t1)) <= max_norm:
        return t0, t1
    n0 = math.sqrt(dot2(a0, a1, a0, a1))
    if n0 >= max_norm:
        return a0 / n0 * max_norm, a1 / n0 * max_norm
    a = dot2(b0, b1, b0, b1)
    if a < 1e-18:
        return a0, a1
    # largest s in [0, 1] with |a + s b| = max_norm
    b = 2.0 * dot2(a0, a1, b0, b1)
    c = dot2(a0, a1, a0, a1) - max_norm**2
    s = (-b + math.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a)
    return a0 + s * b0, a1 + s * b1


@njit(cache=True)
def _limit_tilt(u0, u1, u2, max_angle):
    """Rotate the unit vector ``u`` towards world down-axis (0, 0, 1) until its tilt is at
    most ``max_angle``."""
    dot = min(max(u2, -1.0), 1.0)
    if math.acos(dot) <= max_angle:
        return u0, u1, u2
    n = math.sqrt(dot3(u0, u1, 0.0, u0, u1, 0.0))
    r0, r1 = (1.0, 0.0) if n < 1e-9 else (u0 / n, u1 / n)
    s = math.sin(max_angle)
    return s * r0, s * r1, math.cos(max_angle)

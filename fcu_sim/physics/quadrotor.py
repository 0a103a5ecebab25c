"""6-DoF quadrotor rigid body with rotors, drag and ground contact (thesis eqs. 2.1-2.2).

World frame NED, body frame FRD, attitude quaternion ``q = [w, x, y, z]`` (body -> world).
The state vector is ``x = [p(3), v(3), q(4), ω(3), Ω(4)]``: position and velocity in NED,
body rates in FRD, rotor speeds in rad/s.

.. math::

    \\dot R = R S(\\omega), \\quad J\\dot\\omega = -S(\\omega)J\\omega + \\tau_e + \\tau_c
    \\qquad (2.1)

    \\dot p = v, \\quad m\\dot v = m g e_3 + R(-T_c e_3) + f_e \\qquad (2.2, NED)

with rotor thrust ``F_i = k_f Ω_i²``, yaw reaction ``±k_m F_i``, first-order motor lag with
separate up/down time constants, body drag ``f_e = -c_D‖v_a‖v_a`` on the air-relative
velocity ``v_a`` and optional rotor drag ``-k_rd Σ Ω_i v_a⊥``. The integrator is classical
RK4 at a fixed step (1 kHz by default); the ground is handled after each step.

The kernel is jitted with numba: it runs at 1 kHz, 100x faster than real time is the goal,
and a NumPy version costs ~60 µs a step against ~2 µs here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

N_STATE = 17
# Indices into the parameter vector of the kernel (kept flat for numba).
_P_MASS, _P_G, _P_KF, _P_KM, _P_TAU_UP, _P_TAU_DN, _P_OMEGA_MAX, _P_CD, _P_KRD, _P_RIG = range(10)
_P_JINV = 10  # 9 entries, row-major J^-1
_P_J = 19  # 9 entries, row-major J
_P_ROTOR = 28  # 4 x (rx, ry, rz, spin)
_N_PARAMS = 44

RIG_NONE = 0
RIG_PITCH_X = 1  # the ANT-X 2-DoF rig of thesis §2.5: pitch rotation and x motion only


@dataclass(frozen=True)
class RigidBodyParams:
    """Physical parameters of a quadrotor (SI units, body FRD).

    ``rotor_positions`` are FRD metres, ``rotor_spin`` +1 for CCW seen from above (yaw
    reaction along +z_FRD, PX4's KM > 0) and -1 for CW, in PX4 motor order.
    """

    mass: float
    inertia: np.ndarray
    k_f: float
    k_m: float
    tau_up: float
    tau_down: float
    omega_max: float
    rotor_positions: np.ndarray
    rotor_spin: np.ndarray
    c_drag: float = 0.0
    k_rotor_drag: float = 0.0
    gravity: float = 9.81
    rig: int = RIG_NONE
    kernel_params: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        J = np.array(self.inertia, dtype=float).reshape(3, 3)
        p = np.zeros(_N_PARAMS)
        p[_P_MASS] = self.mass
        p[_P_G] = self.gravity
        p[_P_KF] = self.k_f
        p[_P_KM] = self.k_m
        p[_P_TAU_UP] = self.tau_up
        p[_P_TAU_DN] = self.tau_down
        p[_P_OMEGA_MAX] = self.omega_max
        p[_P_CD] = self.c_drag
        p[_P_KRD] = self.k_rotor_drag
        p[_P_RIG] = self.rig
        p[_P_JINV : _P_JINV + 9] = np.linalg.inv(J).ravel()
        p[_P_J : _P_J + 9] = J.ravel()
        for i in range(4):
            p[_P_ROTOR + 4 * i : _P_ROTOR + 4 * i + 3] = self.rotor_positions[i]
            p[_P_ROTOR + 4 * i + 3] = self.rotor_spin[i]
        object.__setattr__(self, "inertia", J)
        object.__setattr__(self, "kernel_params", p)

    @property
    def max_thrust(self) -> float:
        """Total thrust with every rotor at Ω_max [N]."""
        return 4.0 * self.k_f * self.omega_max**2

    def hover_omega(self) -> float:
        """Rotor speed that holds the weight [rad/s]."""
        return float(np.sqrt(self.mass * self.gravity / (4.0 * self.k_f)))


@njit(cache=True)
def _derivative(x, omega_ref, prm, f_ext, tau_ext, wind, out):
    m = prm[_P_MASS]
    kf = prm[_P_KF]
    vx, vy, vz = x[3], x[4], x[5]
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    # R (body -> world)
    r00 = 1 - 2 * (qy * qy + qz * qz)
    r01 = 2 * (qx * qy - qw * qz)
    r02 = 2 * (qx * qz + qw * qy)
    r10 = 2 * (qx * qy + qw * qz)
    r11 = 1 - 2 * (qx * qx + qz * qz)
    r12 = 2 * (qy * qz - qw * qx)
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    # air-relative velocity, in world and body
    ax_, ay_, az_ = vx - wind[0], vy - wind[1], vz - wind[2]
    bvx = r00 * ax_ + r10 * ay_ + r20 * az_
    bvy = r01 * ax_ + r11 * ay_ + r21 * az_
    # rotors: thrust along -z_FRD, torque r x F and yaw reaction spin * k_m * F along +z
    thrust = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    omega_sum = 0.0
    for i in range(4):
        om = x[13 + i]
        if om < 0.0:
            om = 0.0
        fi = kf * om * om
        thrust += fi
        omega_sum += om
        base = _P_ROTOR + 4 * i
        rx, ry = prm[base], prm[base + 1]
        # r x (0, 0, -f) = (-ry f, rx f, 0)
        tx += -ry * fi
        ty += rx * fi
        tz += prm[base + 3] * prm[_P_KM] * fi
        # motor lag, separate up / down time constants, saturated reference
        ref = omega_ref[i]
        if ref > prm[_P_OMEGA_MAX]:
            ref = prm[_P_OMEGA_MAX]
        if ref < 0.0:
            ref = 0.0
        tau = prm[_P_TAU_UP] if ref > x[13 + i] else prm[_P_TAU_DN]
        out[13 + i] = (ref - x[13 + i]) / tau
    # rotor drag (body, horizontal) and body drag (world), eq. (2.2) f_e
    krd = prm[_P_KRD] * omega_sum
    fbx = -krd * bvx
    fby = -krd * bvy
    fbz = -thrust
    speed = np.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    cd = prm[_P_CD]
    fx = r00 * fbx + r01 * fby + r02 * fbz - cd * speed * ax_ + f_ext[0]
    fy = r10 * fbx + r11 * fby + r12 * fbz - cd * speed * ay_ + f_ext[1]
    fz = r20 * fbx + r21 * fby + r22 * fbz - cd * speed * az_ + f_ext[2]
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = fx / m
    out[4] = fy / m
    out[5] = fz / m + prm[_P_G]
    # q_dot = 0.5 q ⊗ (0, ω)
    out[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    # J ω_dot = -ω x Jω + τ_c + τ_e  eq. (2.1)
    J = prm[_P_J : _P_J + 9]
    jw0 = J[0] * wx + J[1] * wy + J[2] * wz
    jw1 = J[3] * wx + J[4] * wy + J[5] * wz
    jw2 = J[6] * wx + J[7] * wy + J[8] * wz
    m0 = -(wy * jw2 - wz * jw1) + tx + tau_ext[0]
    m1 = -(wz * jw0 - wx * jw2) + ty + tau_ext[1]
    m2 = -(wx * jw1 - wy * jw0) + tz + tau_ext[2]
    Ji = prm[_P_JINV : _P_JINV + 9]
    out[10] = Ji[0] * m0 + Ji[1] * m1 + Ji[2] * m2
    out[11] = Ji[3] * m0 + Ji[4] * m1 + Ji[5] * m2
    out[12] = Ji[6] * m0 + Ji[7] * m1 + Ji[8] * m2
    if prm[_P_RIG] == RIG_PITCH_X:
        # eqs. (2.26)-(2.27): only pitch rotation and longitudinal motion
        out[1] = 0.0
        out[2] = 0.0
        out[4] = 0.0
        out[5] = 0.0
        out[10] = 0.0
        out[12] = 0.0


@njit(cache=True)
def rk4_step(x, omega_ref, prm, f_ext, tau_ext, wind, dt):
    """One classical RK4 step of the free dynamics, then renormalise q and apply the ground.

    Returns ``(x_next, on_ground)``.
    """
    xn = x.copy()
    on_ground = rk4_inplace(xn, omega_ref, prm, f_ext, tau_ext, wind, dt,
                            np.empty((5, x.shape[0])))
    return xn, on_ground


@njit(cache=True)
def rk4_inplace(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work):
    """:func:`rk4_step` on ``x`` in place, with ``work`` (5, n) as scratch (no allocation);
    returns ``on_ground``."""
    n = x.shape[0]
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    _derivative(x, omega_ref, prm, f_ext, tau_ext, wind, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    _derivative(tmp, omega_ref, prm, f_ext, tau_ext, wind, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    _derivative(tmp, omega_ref, prm, f_ext, tau_ext, wind, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    _derivative(tmp, omega_ref, prm, f_ext, tau_ext, wind, k4)
    for i in range(n):
        x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    qn = np.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    for i in range(6, 10):
        x[i] /= qn
    return _ground_contact(x, prm, f_ext)


@njit(cache=True)
def rk4_steps(x, omega_ref, prm, f_ext, tau_ext, wind, dt, n):
    """``n`` RK4 steps with constant inputs; returns ``(x_next, on_ground)``."""
    on_ground = False
    for _ in range(n):
        x, on_ground = rk4_step(x, omega_ref, prm, f_ext, tau_ext, wind, dt)
    return x, on_ground


@njit(cache=True)
def _ground_contact(x, prm, f_ext):
    """Floor at z = 0 (NED): no sinking, no bouncing, no sliding while the thrust cannot lift.

    A vehicle at or below the floor whose upward force does not exceed its weight is held
    level on the floor with zero velocity and rates (its yaw is kept); as soon as the thrust
    lifts it, it leaves the floor with the free dynamics.
    """
    if prm[_P_RIG] == RIG_PITCH_X or x[2] < 0.0:
        return False
    thrust = 0.0
    for i in range(4):
        om = max(x[13 + i], 0.0)
        thrust += prm[_P_KF] * om * om
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    r22 = 1 - 2 * (qx * qx + qy * qy)
    up_force = thrust * r22 - f_ext[2]
    weight = prm[_P_MASS] * prm[_P_G]
    x[2] = 0.0
    if up_force > weight and x[5] <= 0.0:
        return False
    for i in range(3, 6):
        x[i] = 0.0
    for i in range(10, 13):
        x[i] = 0.0
    # level the attitude, keep the heading
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    x[6] = np.cos(yaw / 2)
    x[7] = 0.0
    x[8] = 0.0
    x[9] = np.sin(yaw / 2)
    return True


class Quadrotor:
    """Stepped quadrotor model: ``step(dt, omega_ref)`` advances the state in place.

    External wrenches (wind, payload change, faults) enter through :attr:`f_ext` (NED, N),
    :attr:`tau_ext` (FRD, N m) and :attr:`wind` (NED air velocity, m/s), which the caller may
    set before any step.
    """

    def __init__(self, params: RigidBodyParams, x0: np.ndarray | None = None):
        self.params = params
        self.x = np.zeros(N_STATE)
        self.x[6] = 1.0
        if x0 is not None:
            self.x[:] = x0
        self.f_ext = np.zeros(3)
        self.tau_ext = np.zeros(3)
        self.wind = np.zeros(3)
        self.on_ground = self.x[2] >= 0.0

    def step(self, dt: float, omega_ref: np.ndarray) -> None:
        self.x, self.on_ground = rk4_step(
            self.x, omega_ref, self.params.kernel_params, self.f_ext, self.tau_ext, self.wind, dt
        )

    # convenient views
    @property
    def position(self) -> np.ndarray:
        return self.x[0:3]

    @property
    def velocity(self) -> np.ndarray:
        return self.x[3:6]

    @property
    def quaternion(self) -> np.ndarray:
        return self.x[6:10]

    @property
    def rates(self) -> np.ndarray:
        return self.x[10:13]

    @property
    def rotor_speeds(self) -> np.ndarray:
        return self.x[13:17]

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

from fcu_sim.physics.lanes import LANES, get, n_lanes, put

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


# ---- one physics source, two drivers ---------------------------------------------------
# The right-hand side, the RK4 stages and the floor are written once over (array, row,
# lane) with the accessors of fcu_sim.physics.lanes: the single vehicle passes
# ``lanes=None`` and state vectors, the batch a block of LANES members, member innermost.
# Each lane computes exactly the scalar operations (no fastmath: no FMA contraction;
# vector sqrt and division are IEEE-exact), so both drivers agree bit for bit.


@njit(cache=True)
def _row3(a, i, j, lanes):
    """Rows ``i .. i + 2`` of lane ``j``."""
    return get(a, i, j, lanes), get(a, i + 1, j, lanes), get(a, i + 2, j, lanes)


@njit(cache=True, error_model="numpy")
def _rhs(x, omega_ref, prm, f_ext, tau_ext, wind, out, lanes):
    """``out = ẋ`` of every lane: eqs. (2.1)-(2.2) with rotors, motor lag and drag."""
    for j in range(n_lanes(lanes)):
        m = get(prm, _P_MASS, j, lanes)
        kf = get(prm, _P_KF, j, lanes)
        vx, vy, vz = get(x, 3, j, lanes), get(x, 4, j, lanes), get(x, 5, j, lanes)
        qw, qx = get(x, 6, j, lanes), get(x, 7, j, lanes)
        qy, qz = get(x, 8, j, lanes), get(x, 9, j, lanes)
        wx, wy, wz = get(x, 10, j, lanes), get(x, 11, j, lanes), get(x, 12, j, lanes)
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
        ax_ = vx - get(wind, 0, j, lanes)
        ay_ = vy - get(wind, 1, j, lanes)
        az_ = vz - get(wind, 2, j, lanes)
        bvx = r00 * ax_ + r10 * ay_ + r20 * az_
        bvy = r01 * ax_ + r11 * ay_ + r21 * az_
        # rotors: thrust along -z_FRD, torque r x F and yaw reaction spin * k_m * F along +z
        thrust = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        omega_sum = 0.0
        omax = get(prm, _P_OMEGA_MAX, j, lanes)
        tau_up, tau_dn = get(prm, _P_TAU_UP, j, lanes), get(prm, _P_TAU_DN, j, lanes)
        km = get(prm, _P_KM, j, lanes)
        for i in range(4):
            om_i = get(x, 13 + i, j, lanes)
            om = 0.0 if om_i < 0.0 else om_i
            fi = kf * om * om
            thrust += fi
            omega_sum += om
            base = _P_ROTOR + 4 * i
            rx, ry = get(prm, base, j, lanes), get(prm, base + 1, j, lanes)
            # r x (0, 0, -f) = (-ry f, rx f, 0)
            tx += -ry * fi
            ty += rx * fi
            tz += get(prm, base + 3, j, lanes) * km * fi
            # motor lag, separate up / down time constants, saturated reference
            ref = get(omega_ref, i, j, lanes)
            ref = omax if ref > omax else ref
            ref = 0.0 if ref < 0.0 else ref
            tau = tau_up if ref > om_i else tau_dn
            put(out, 13 + i, j, lanes, (ref - om_i) / tau)
        # rotor drag (body, horizontal) and body drag (world), eq. (2.2) f_e
        krd = get(prm, _P_KRD, j, lanes) * omega_sum
        fbx = -krd * bvx
        fby = -krd * bvy
        fbz = -thrust
        speed = np.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
        cd = get(prm, _P_CD, j, lanes)
        fx = r00 * fbx + r01 * fby + r02 * fbz - cd * speed * ax_ + get(f_ext, 0, j, lanes)
        fy = r10 * fbx + r11 * fby + r12 * fbz - cd * speed * ay_ + get(f_ext, 1, j, lanes)
        fz = r20 * fbx + r21 * fby + r22 * fbz - cd * speed * az_ + get(f_ext, 2, j, lanes)
        # J ω_dot = -ω x Jω + τ_c + τ_e  eq. (2.1)
        J0, J1, J2 = _row3(prm, _P_J, j, lanes)
        J3, J4, J5 = _row3(prm, _P_J + 3, j, lanes)
        J6, J7, J8 = _row3(prm, _P_J + 6, j, lanes)
        jw0 = J0 * wx + J1 * wy + J2 * wz
        jw1 = J3 * wx + J4 * wy + J5 * wz
        jw2 = J6 * wx + J7 * wy + J8 * wz
        m0 = -(wy * jw2 - wz * jw1) + tx + get(tau_ext, 0, j, lanes)
        m1 = -(wz * jw0 - wx * jw2) + ty + get(tau_ext, 1, j, lanes)
        m2 = -(wx * jw1 - wy * jw0) + tz + get(tau_ext, 2, j, lanes)
        I0, I1, I2 = _row3(prm, _P_JINV, j, lanes)
        I3, I4, I5 = _row3(prm, _P_JINV + 3, j, lanes)
        I6, I7, I8 = _row3(prm, _P_JINV + 6, j, lanes)
        # eqs. (2.26)-(2.27), the rig: only pitch rotation and longitudinal motion
        free = get(prm, _P_RIG, j, lanes) != RIG_PITCH_X
        put(out, 0, j, lanes, vx)
        put(out, 1, j, lanes, vy if free else 0.0)
        put(out, 2, j, lanes, vz if free else 0.0)
        put(out, 3, j, lanes, fx / m)
        put(out, 4, j, lanes, fy / m if free else 0.0)
        put(out, 5, j, lanes, fz / m + get(prm, _P_G, j, lanes) if free else 0.0)
        # q_dot = 0.5 q ⊗ (0, ω)
        put(out, 6, j, lanes, 0.5 * (-qx * wx - qy * wy - qz * wz))
        put(out, 7, j, lanes, 0.5 * (qw * wx + qy * wz - qz * wy))
        put(out, 8, j, lanes, 0.5 * (qw * wy - qx * wz + qz * wx))
        put(out, 9, j, lanes, 0.5 * (qw * wz + qx * wy - qy * wx))
        put(out, 10, j, lanes, I0 * m0 + I1 * m1 + I2 * m2 if free else 0.0)
        put(out, 11, j, lanes, I3 * m0 + I4 * m1 + I5 * m2)
        put(out, 12, j, lanes, I6 * m0 + I7 * m1 + I8 * m2 if free else 0.0)


@njit(cache=True, error_model="numpy")
def _rk4_stages(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work, lanes):
    """Classical RK4 of every lane in place, then renormalise q; ``work`` (5, 17 lanes)
    holds k1..k4 and the stage state."""
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    nl = n_lanes(lanes)
    _rhs(x, omega_ref, prm, f_ext, tau_ext, wind, k1, lanes)
    for i in range(N_STATE):
        for j in range(nl):
            put(tmp, i, j, lanes, get(x, i, j, lanes) + 0.5 * dt * get(k1, i, j, lanes))
    _rhs(tmp, omega_ref, prm, f_ext, tau_ext, wind, k2, lanes)
    for i in range(N_STATE):
        for j in range(nl):
            put(tmp, i, j, lanes, get(x, i, j, lanes) + 0.5 * dt * get(k2, i, j, lanes))
    _rhs(tmp, omega_ref, prm, f_ext, tau_ext, wind, k3, lanes)
    for i in range(N_STATE):
        for j in range(nl):
            put(tmp, i, j, lanes, get(x, i, j, lanes) + dt * get(k3, i, j, lanes))
    _rhs(tmp, omega_ref, prm, f_ext, tau_ext, wind, k4, lanes)
    for i in range(N_STATE):
        for j in range(nl):
            put(x, i, j, lanes, get(x, i, j, lanes) + dt / 6.0 * (
                get(k1, i, j, lanes) + 2.0 * get(k2, i, j, lanes)
                + 2.0 * get(k3, i, j, lanes) + get(k4, i, j, lanes)))
    for j in range(nl):
        q0, q1 = get(x, 6, j, lanes), get(x, 7, j, lanes)
        q2, q3 = get(x, 8, j, lanes), get(x, 9, j, lanes)
        qn = np.sqrt(q0 ** 2 + q1 ** 2 + q2 ** 2 + q3 ** 2)
        put(x, 6, j, lanes, q0 / qn)
        put(x, 7, j, lanes, q1 / qn)
        put(x, 8, j, lanes, q2 / qn)
        put(x, 9, j, lanes, q3 / qn)


@njit(cache=True)
def _ground(x, prm, f_ext, j, lanes):
    """Floor at z = 0 (NED) for lane ``j``: no sinking, no bouncing, no sliding while the
    thrust cannot lift; returns ``on_ground``.

    A vehicle at or below the floor whose upward force does not exceed its weight is held
    level on the floor with zero velocity and rates (its yaw is kept); as soon as the thrust
    lifts it, it leaves the floor with the free dynamics.
    """
    if get(prm, _P_RIG, j, lanes) == RIG_PITCH_X or get(x, 2, j, lanes) < 0.0:
        return False
    kf = get(prm, _P_KF, j, lanes)
    thrust = 0.0
    for i in range(4):
        om = max(get(x, 13 + i, j, lanes), 0.0)
        thrust += kf * om * om
    qw, qx = get(x, 6, j, lanes), get(x, 7, j, lanes)
    qy, qz = get(x, 8, j, lanes), get(x, 9, j, lanes)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    up_force = thrust * r22 - get(f_ext, 2, j, lanes)
    weight = get(prm, _P_MASS, j, lanes) * get(prm, _P_G, j, lanes)
    put(x, 2, j, lanes, 0.0)
    if up_force > weight and get(x, 5, j, lanes) <= 0.0:
        return False
    for i in (3, 4, 5, 7, 8, 10, 11, 12):
        put(x, i, j, lanes, 0.0)
    # level the attitude, keep the heading
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    put(x, 6, j, lanes, np.cos(yaw / 2))
    put(x, 9, j, lanes, np.sin(yaw / 2))
    return True


@njit(cache=True)
def _derivative(x, omega_ref, prm, f_ext, tau_ext, wind, out):
    """``out = ẋ`` of one vehicle (eqs. 2.1-2.2)."""
    _rhs(x, omega_ref, prm, f_ext, tau_ext, wind, out, None)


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
    """:func:`rk4_step` on ``x`` in place, with ``work`` (5, 17) as scratch (no allocation);
    returns ``on_ground``."""
    _rk4_stages(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work, None)
    return _ground(x, prm, f_ext, 0, None)


@njit(cache=True)
def rk4_lanes(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work, on_ground):
    """:func:`rk4_inplace` for a block of :data:`LANES` members stored member-innermost:
    ``x`` (17 LANES), ``omega_ref`` (4 LANES), ``prm`` (44 LANES), ``f_ext``, ``tau_ext``,
    ``wind`` (3 LANES), ``work`` (5, 17 LANES); advances the first ``on_ground.shape[0]``
    (<= LANES) lanes and writes ``on_ground[j]`` (0 or 1)."""
    n = on_ground.shape[0]
    if n == 1:  # a lone member: the scalar driver on lane 0 (the vector loops' checks cost)
        x0, p0, f0 = x[::LANES], prm[::LANES], f_ext[::LANES]
        _rk4_stages(x0, omega_ref[::LANES], p0, f0, tau_ext[::LANES], wind[::LANES], dt,
                    work[:, :N_STATE], None)
        on_ground[0] = 1 if _ground(x0, p0, f0, 0, None) else 0
        return
    _rk4_stages(x, omega_ref, prm, f_ext, tau_ext, wind, dt, work, n)
    for j in range(n):
        on_ground[j] = 1 if _ground(x, prm, f_ext, j, n) else 0


@njit(cache=True)
def rk4_steps(x, omega_ref, prm, f_ext, tau_ext, wind, dt, n):
    """``n`` RK4 steps with constant inputs; returns ``(x_next, on_ground)``."""
    on_ground = False
    for _ in range(n):
        x, on_ground = rk4_step(x, omega_ref, prm, f_ext, tau_ext, wind, dt)
    return x, on_ground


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

"""Ch. 2 position cascade: MRAC xy + altitude PI / filtered-D, attitude extraction (§2.2.2).

:class:`AdaptivePositionController` is the clock-free core the FCC hosts:
``update(t, state, p_sp, yaw_sp) -> AttitudeCommand`` (attitude quaternion ``[w,x,y,z]``
FRD -> NED and normalised collective, i.e. SET_ATTITUDE_TARGET), with its internals in
:meth:`status`. It never touches a socket or a clock.

Frames. The thesis writes eqs. (2.2)-(2.6) with the third axis up; here the world is NED
and the body FRD. The conversion is done once, in :meth:`_force_ned`:

* horizontal: eq. (2.14) holds as printed in NED with FRD angles (North is driven by
  :math:`-g\\theta`, East by :math:`+g\\phi`), so ``u = [theta_p, phi_p]`` from
  :class:`~fcc.adaptive.mrac.XyMrac` asks for :math:`f_{d,N} = -mg\\theta_p`,
  :math:`f_{d,E} = mg\\phi_p` (eqs. 2.12-2.13);
* vertical: eq. (2.4) is evaluated on height :math:`h = -p_D` and climb rate
  :math:`-v_D`; its up-force :math:`f_{d,z}` becomes :math:`f_{d,D} = -f_{d,z}`;
* attitude extraction eq. (2.6): the FRD body z axis points down, so
  :math:`b_{p3} = -f_d/\\|f_d\\|`; with :math:`b_{p1}^c = [\\cos\\psi_d, \\sin\\psi_d, 0]`,
  :math:`b_{p2} = b_{p3}\\times b_{p1}^c/\\|\\cdot\\|`, :math:`b_{p1} = b_{p2}\\times b_{p3}`
  (the printed formula, unchanged), :math:`T_c^d = \\|f_d\\|` (eq. 2.5).

The achieved tilt :math:`w` of eq. (2.19) is measured as the tilt of the actual thrust
axis in the same world-frame sense as ``u`` (:func:`achieved_tilt`), so that at the
altitude equilibrium ``w = u`` exactly when the attitude loop has converged.

Safety: tilt and thrust limits; a latched fallback (``ok = False`` with a reason) on NaN
input or output, loss of the estimate (invalid flag or older than ``estimate_timeout``) or
a diverging error (``|e| > e_max`` on an axis, or the position error to the ideal
reference beyond ``e_ref_max``). The shell reacts (PX4 position hold) and reports it.

References
----------
Thesis §2.2.2, eqs. (2.3)-(2.6), (2.12)-(2.13); PX4 ``mc_pos_control`` for the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fcc.adaptive.mrac import G, MracDesign, XyMrac
from learnfly.geometry import dcm_to_quat as _dcm_to_quat
from learnfly.geometry import quat_to_dcm as _quat_to_dcm

__all__ = [
    "AdaptivePositionController",
    "AltitudeGains",
    "AttitudeCommand",
    "CascadeDesign",
    "VehicleState",
    "achieved_tilt",
    "attitude_extraction",
    "dcm_to_quat",
    "quat_to_dcm",
]


def quat_to_dcm(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (body -> world) of ``q = [w, x, y, z]`` (normalised first)."""
    q = np.asarray(q, dtype=float)
    return _quat_to_dcm(q / np.linalg.norm(q))


def dcm_to_quat(R: ArrayLike) -> NDArray[np.float64]:
    """``[w, x, y, z]`` (w >= 0) of a rotation matrix."""
    return _dcm_to_quat(np.ascontiguousarray(R, dtype=float))


def attitude_extraction(f_d_ned: ArrayLike, yaw_d: float) -> tuple[NDArray[np.float64], float]:
    """Eqs. (2.5)-(2.6) in NED/FRD: reference attitude ``q_p`` and thrust ``T = ||f_d||``."""
    f = np.asarray(f_d_ned, dtype=float)
    T = float(np.linalg.norm(f))
    b3 = -f / T  # FRD z axis points down, against the thrust
    b1c = np.array([math.cos(yaw_d), math.sin(yaw_d), 0.0])  # heading, eq. (2.6)
    b2 = np.cross(b3, b1c)
    b2 /= np.linalg.norm(b2)
    b1 = np.cross(b2, b3)
    return dcm_to_quat(np.column_stack([b1, b2, b3])), T


def achieved_tilt(q: ArrayLike) -> NDArray[np.float64]:
    """World-frame tilt ``w = [theta, phi]`` of the thrust axis (same sense as ``u``).

    The thrust acceleration per unit of its vertical part is ``g [-theta, phi]``:
    ``theta = R_02 / R_22``, ``phi = -R_12 / R_22`` (``tan`` of pitch / roll at zero yaw).
    """
    R = quat_to_dcm(q)
    return np.array([R[0, 2] / R[2, 2], -R[1, 2] / R[2, 2]])


@dataclass(frozen=True)
class AltitudeGains:
    """Eq. (2.4) gains, per unit mass (accelerations): ``k_p`` [1/s] on the height error,
    ``k_pi`` [1/s], ``k_i`` [1/s²] on the climb-rate error, ``k_d`` [-] and filter
    ``T`` [rad/s] of the output derivative, ``i_max`` [m/s²] integrator limit."""

    k_p: float = 1.5
    k_pi: float = 4.0
    k_i: float = 2.0
    k_d: float = 0.1
    T: float = 30.0
    i_max: float = 3.0


@dataclass(frozen=True)
class CascadeDesign:
    """The position cascade around the MRAC (§2.2.2).

    ``mass`` and ``hover_thrust`` are what the controller believes (normalised collective
    = ``hover_thrust * T / (mass g)``), ``tilt_max`` [rad] limits the total tilt,
    ``thrust_min``/``thrust_max`` the normalised collective, ``estimate_timeout`` [s] the
    age of the state after which the estimate is lost, ``e_ref_max`` [m] the divergence
    bound on ``|p - p_i|``.
    """

    mrac: MracDesign = field(default_factory=MracDesign)
    mrac_y: MracDesign | None = None
    axes: tuple[str, ...] = ("x", "y")
    mass: float = 0.25
    hover_thrust: float = 0.37
    g: float = G
    altitude: AltitudeGains = field(default_factory=AltitudeGains)
    tilt_max: float = 0.6
    thrust_min: float = 0.05
    thrust_max: float = 0.9
    estimate_timeout: float = 0.2
    e_ref_max: float = 1.5


@dataclass(frozen=True)
class VehicleState:
    """What the FCC knows of the vehicle: sim time of the sample [s], NED position [m],
    velocity [m/s], attitude ``[w, x, y, z]`` FRD -> NED, and whether it is valid."""

    t: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    valid: bool = True


@dataclass(frozen=True)
class AttitudeCommand:
    """SET_ATTITUDE_TARGET content; ``ok = False`` means "fall back" (see ``reason``)."""

    q_d: NDArray[np.float64]
    thrust: float
    ok: bool
    reason: str = ""


class AdaptivePositionController:
    """Ch. 2 architecture (Fig. 2.2) minus the attitude loop, which the FCU closes."""

    def __init__(self, design: CascadeDesign):
        self.design = design
        self.mrac = XyMrac(design.mrac, design.mrac_y, design.axes)
        self.engaged = False
        self.fallback = False
        self.reason = ""
        self._t_last: float | None = None
        self._i_z = 0.0
        self._d_state = 0.0
        self.f_d_ned = np.zeros(3)
        self.u = np.zeros(2)
        self.w = np.zeros(2)
        self.q_d = np.array([1.0, 0.0, 0.0, 0.0])
        self.thrust = design.hover_thrust

    def engage(self, state: VehicleState) -> None:
        """Start at the current position (regressor origin, references at rest)."""
        self.mrac.reset(np.asarray(state.position[:2], dtype=float))
        self._t_last = None
        self._i_z = 0.0
        self._d_state = -float(state.velocity[2])
        self.engaged = True
        self.fallback = False
        self.reason = ""

    def _fail(self, reason: str) -> AttitudeCommand:
        if not self.fallback:
            self.fallback = True
            self.reason = reason
        return AttitudeCommand(self.q_d.copy(), float(self.thrust), False, self.reason)

    def _altitude(self, dt: float, h: float, h_dot: float, h_sp: float) -> float:
        """Eq. (2.4) on height (z up): up-force [N]."""
        a = self.design.altitude
        m = self.design.mass
        e_v = a.k_p * (h_sp - h) - h_dot  # k_p^z (p_z^d - p_z) - v_z
        self._i_z = float(np.clip(self._i_z + a.k_i * e_v * dt, -a.i_max, a.i_max))
        decay = math.exp(-a.T * dt)
        d_out = a.k_d * a.T * (h_dot - self._d_state)  # k_d sT/(s+T) v_z
        self._d_state = decay * self._d_state + (1.0 - decay) * h_dot
        return m * (a.k_pi * e_v + self._i_z - d_out) + m * self.design.g  # eq. (2.4)

    def _force_ned(self, u: NDArray, f_up: float) -> NDArray:
        d = self.design
        mg = d.mass * d.g
        f_h = np.array([-mg * u[0], mg * u[1]])  # eqs. (2.12)-(2.13), NED
        f_up = max(f_up, 0.1 * mg)
        # total tilt limit (horizontal priority to the vertical, as PX4)
        lim = f_up * math.tan(d.tilt_max)
        n = float(np.linalg.norm(f_h))
        if n > lim:
            f_h *= lim / n
        return np.array([f_h[0], f_h[1], -f_up])

    def update(self, t: float, state: VehicleState, p_sp: ArrayLike,
               yaw_sp: float = 0.0) -> AttitudeCommand:
        """One step at sim time ``t`` towards the NED set-point ``p_sp`` [m]."""
        d = self.design
        if self.fallback:
            return self._fail(self.reason)
        p_sp = np.asarray(p_sp, dtype=float)
        vec = np.concatenate([state.position, state.velocity, state.quaternion, p_sp])
        if not np.all(np.isfinite(vec)) or not math.isfinite(yaw_sp):
            return self._fail("nan input")
        if not state.valid:
            return self._fail("estimate lost")
        if t - state.t > d.estimate_timeout:
            return self._fail(f"estimate stale ({t - state.t:.2f} s)")
        if not self.engaged:
            self.engage(state)
        dt = 0.0 if self._t_last is None else min(max(t - self._t_last, 0.0), 0.04)
        self._t_last = t
        self.w = achieved_tilt(state.quaternion)
        self.u = self.mrac.update(t, state.position[:2], state.velocity[:2], self.w, p_sp[:2])
        f_up = self._altitude(dt, -state.position[2], -state.velocity[2], -p_sp[2])
        self.f_d_ned = self._force_ned(self.u, f_up)
        q_d, T = attitude_extraction(self.f_d_ned, yaw_sp)  # eqs. (2.5)-(2.6)
        thrust = float(np.clip(d.hover_thrust * T / (d.mass * d.g), d.thrust_min,
                               d.thrust_max))
        if not (np.all(np.isfinite(q_d)) and math.isfinite(thrust)):
            return self._fail("nan output")
        self.q_d, self.thrust = q_d, thrust
        if self.mrac.diverged:
            return self._fail("diverging error")
        e_ref = float(np.linalg.norm(state.position[:2] - self.mrac.ideal_position()))
        if e_ref > d.e_ref_max:
            return self._fail(f"diverging error (|p - p_i| = {e_ref:.2f} m)")
        return AttitudeCommand(q_d, thrust, True)

    def status(self) -> dict[str, object]:
        """Internals for the FCC status and the log (JSON-friendly)."""
        return {
            "controller": "mrac-hedging" if self.design.mrac.hedging else "mrac",
            "engaged": self.engaged,
            "fallback": self.fallback,
            "reason": self.reason,
            "u": self.u.tolist(),
            "w": self.w.tolist(),
            "f_d_ned": self.f_d_ned.tolist(),
            "q_d": self.q_d.tolist(),
            "thrust": self.thrust,
            "i_z": self._i_z,
            "mrac": self.mrac.status(),
        }

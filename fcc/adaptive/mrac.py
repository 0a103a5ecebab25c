"""Horizontal MRAC of thesis Ch. 2: standard (eq. 2.18) and hedging (eq. 2.19) reference.

Per horizontal axis the linearised near-hover model (eq. 2.14) is a double integrator
driven by the achieved tilt :math:`w` (pitch for North, roll for East):

.. math::

    \\dot x = A x + B w, \\quad x = [p, v]^T, \\quad
    A = \\begin{bmatrix}0&1\\\\0&0\\end{bmatrix}, \\quad B = [0, s g]^T
    \\qquad (2.14)

with :math:`s = -1` for North/pitch and :math:`s = +1` for East/roll. Eq. (2.14) holds as
printed in NED with FRD angles (:math:`\\dot v_N = -g\\theta`, :math:`\\dot v_E = g\\phi`),
so no sign change is needed at the boundary. The laws, one line each in
:meth:`MracAxis.step`:

.. math::

    \\dot x_i &= A_r x_i + B_r c \\qquad (2.18)\\\\
    \\dot x_r &= A_r x_r + B_r c + B(w - u) \\qquad (2.19)\\\\
    u &= -\\hat W_x^T x + K_r c \\qquad (2.20)\\\\
    \\dot{\\hat W}_x &= \\gamma\\,\\mathrm{Proj}[\\hat W_x, x e^T P B],
        \\quad e = x - x_r \\;(\\text{standard: } x - x_i) \\qquad (2.21)\\\\
    0 &= A_r^T P + P A_r + Q \\qquad (2.22)

:math:`A_r = [[0, 1], [-\\omega_n^2, -2\\zeta\\omega_n]]`, :math:`B_r = [0, \\omega_n^2]^T`,
so :math:`K_r = \\omega_n^2/(s g)` and the ideal gain (Assumption 1) is
:math:`W_x = s[\\omega_n^2, 2\\zeta\\omega_n]/g`, learnt from :math:`\\hat W_x(0) = 0`.

The regressor :math:`x` is the state relative to the controller's origin (the engagement
point, :attr:`XyMrac.origin`), as in §2.4 where the synthesis uses zero initial conditions.
Taken literally the law has a set-point-dependent hold stability limit (see
``docs/adaptive.md``).

The core is clock-free: ``step(dt, ...)`` / ``update(t, ...)`` with sim time passed in.

References
----------
Thesis §2.2.4, §2.3, eqs. (2.12)-(2.22). B. C. Gruenwald et al., Int. J. Control 2016
(ref. [51]); E. N. Johnson, A. J. Calise, "Limited authority adaptive flight control for
reusable launch vehicles", JGCR 26(6), 2003 (hedging, ref. [59]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, solve_continuous_lyapunov

from fcc.adaptive.projection import rectangular_projection

__all__ = ["G", "MracAxis", "MracDesign", "XyMrac"]

G = 9.81


@dataclass(frozen=True)
class MracDesign:
    """Design of one MRAC axis (thesis §2.4 defaults).

    Parameters
    ----------
    omega_n, zeta : reference model natural frequency [rad/s] and damping [-].
    bounds : projection bounds on ``|[W_x_hat]_11|`` [rad/m] and ``|[W_x_hat]_21|`` [rad s/m].
    gamma : adaptation rate [-].
    hedging : True for eq. (2.19) (modified reference), False for eq. (2.18).
    Q : Lyapunov weight of eq. (2.22), (2, 2).
    u_max : tilt command limit [rad] applied to ``u`` after eq. (2.20).
    e_max : |e| position error [m] above which the axis reports divergence.
    proj_eps : transition layer of the rectangular projection.
    """

    omega_n: float = 4.0
    zeta: float = 0.7
    bounds: tuple[float, float] = (1.8, 0.65)
    gamma: float = 100.0
    hedging: bool = True
    Q: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
    u_max: float = 0.35
    e_max: float = 1.0
    proj_eps: float = 0.1
    g: float = G

    def __post_init__(self) -> None:
        for name in ("omega_n", "zeta", "gamma", "u_max", "e_max", "g"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"MracDesign.{name} = {v!r}, must be finite and > 0")
        if len(self.bounds) != 2 or not all(b > 0 for b in self.bounds):
            raise ValueError(f"MracDesign.bounds = {self.bounds!r}, must be two values > 0")
        Qm = np.asarray(self.Q, dtype=float)
        if Qm.shape != (2, 2) or np.linalg.eigvalsh(0.5 * (Qm + Qm.T)).min() <= 0:
            raise ValueError(f"MracDesign.Q = {self.Q!r}, must be 2x2 positive definite")

    @property
    def A_r(self) -> NDArray[np.float64]:
        return np.array([[0.0, 1.0], [-self.omega_n**2, -2.0 * self.zeta * self.omega_n]])

    @property
    def B_r(self) -> NDArray[np.float64]:
        return np.array([0.0, self.omega_n**2])

    @property
    def P(self) -> NDArray[np.float64]:
        # eq. (2.22): A_r^T P + P A_r = -Q
        return solve_continuous_lyapunov(self.A_r.T, -np.asarray(self.Q, dtype=float))

    def B(self, s: float) -> NDArray[np.float64]:
        return np.array([0.0, s * self.g])

    def W_ideal(self, s: float) -> NDArray[np.float64]:
        """Gain of Assumption 1: A_r = A - B W_x^T (for the nominal A of eq. 2.14)."""
        return s * np.array([self.omega_n**2, 2.0 * self.zeta * self.omega_n]) / self.g

    def K_r(self, s: float) -> float:
        """B_r = B K_r."""
        return self.omega_n**2 / (s * self.g)


def _discretise(A_r: NDArray, dt: float) -> tuple[NDArray, NDArray]:
    """Exact zero-order-hold discretisation of ``x' = A_r x + v`` over ``dt``."""
    n = A_r.shape[0]
    blk = np.zeros((2 * n, 2 * n))
    blk[:n, :n] = A_r
    blk[:n, n:] = np.eye(n)
    E = expm(blk * dt)
    return E[:n, :n], E[:n, n:]


@dataclass
class MracAxis:
    """One horizontal axis: reference models, estimate, last command. ``s`` = sign of B."""

    design: MracDesign
    s: float
    x_r: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    x_i: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    W_x_hat: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    u: float = 0.0
    u_raw: float = 0.0
    w: float = 0.0
    e: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    _P: NDArray[np.float64] = field(init=False, repr=False)
    _PB: NDArray[np.float64] = field(init=False, repr=False)
    _disc: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        if self.s not in (-1.0, 1.0):
            raise ValueError(f"MracAxis.s = {self.s!r}, must be -1 (pitch) or +1 (roll)")
        self._P = self.design.P
        self._PB = self._P @ self.design.B(self.s)

    def reset(self, x0: ArrayLike | None = None) -> None:
        """Reference states to ``x0`` (default 0), estimate to zero."""
        x0 = np.zeros(2) if x0 is None else np.asarray(x0, dtype=float)
        self.x_r = x0.copy()
        self.x_i = x0.copy()
        self.W_x_hat = np.zeros(2)
        self.u = self.u_raw = self.w = 0.0
        self.e = np.zeros(2)

    def _propagate(self, dt: float) -> tuple[NDArray, NDArray]:
        key = round(dt * 1e7)
        if key not in self._disc:
            self._disc[key] = _discretise(self.design.A_r, dt)
        return self._disc[key]

    def step(self, dt: float, x: ArrayLike, c: float, w: float) -> float:
        """Advance by ``dt`` with measured state ``x = [p, v]``, command ``c`` and achieved
        tilt ``w``; return the tilt command ``u`` [rad] (after the tilt limit).

        Order: error and adaptation with the current state, then eq. (2.20), then the
        reference models are propagated over ``dt`` with ``c`` and ``w - u`` held.
        """
        d = self.design
        x = np.asarray(x, dtype=float)
        B = d.B(self.s)
        x_ref = self.x_r if d.hedging else self.x_i
        self.e = x - x_ref  # e = x - x_r (hedging) or x - x_i (standard)
        Y = x * float(self.e @ self._PB)  # x e^T P B, (n,) for m = 1
        W_dot = d.gamma * rectangular_projection(self.W_x_hat, Y, np.asarray(d.bounds),
                                                 eps=d.proj_eps)  # eq. (2.21)
        # Euler step; the clip only removes the O(dt) overshoot of a discrete step across
        # the projection face (the continuous law never leaves the box)
        b = np.asarray(d.bounds)
        self.W_x_hat = np.clip(self.W_x_hat + dt * W_dot, -b, b)
        self.u_raw = float(-self.W_x_hat @ x + d.K_r(self.s) * c)  # eq. (2.20)
        self.u = float(np.clip(self.u_raw, -d.u_max, d.u_max))
        self.w = float(w)
        Ad, Bd = self._propagate(dt)
        self.x_i = Ad @ self.x_i + Bd @ (d.B_r * c)  # eq. (2.18)
        # eq. (2.19); the deficit uses the unlimited u so the tilt limit is hedged as well
        self.x_r = Ad @ self.x_r + Bd @ (d.B_r * c + B * (self.w - self.u_raw))
        return self.u

    def status(self) -> dict[str, object]:
        return {
            "W_x_hat": self.W_x_hat.tolist(),
            "x_r": self.x_r.tolist(),
            "x_i": self.x_i.tolist(),
            "e": self.e.tolist(),
            "u": self.u,
            "u_raw": self.u_raw,
            "w": self.w,
            "w_minus_u": self.w - self.u_raw,
        }


class XyMrac:
    """The two horizontal axes of eqs. (2.12)-(2.13): North -> pitch, East -> roll.

    ``update(t, p_ne, v_ne, w, c_ne)`` returns ``u = [theta_p, phi_p]`` [rad], the virtual
    tilt of eqs. (2.12)-(2.13) in the world (NED) frame: the acceleration asked of the
    thrust is ``g [-theta_p, phi_p]``. ``axes = ("x",)`` keeps only North (2-DoF rig).
    """

    def __init__(self, design: MracDesign, design_y: MracDesign | None = None,
                 axes: tuple[str, ...] = ("x", "y")):
        if not set(axes) <= {"x", "y"} or not axes:
            raise ValueError(f"XyMrac: axes = {axes!r}, must be a subset of ('x', 'y')")
        self.axes = tuple(axes)
        self.x = MracAxis(design, -1.0)  # North, pitch: v_N' = -g theta
        self.y = MracAxis(design_y or design, +1.0)  # East, roll: v_E' = +g phi
        self.origin = np.zeros(2)
        self.t_last: float | None = None
        self.diverged = False

    def reset(self, origin_ne: ArrayLike) -> None:
        """Engage at ``origin_ne`` [m]: regressor origin, zero references and estimates."""
        self.origin = np.asarray(origin_ne, dtype=float).copy()
        self.x.reset()
        self.y.reset()
        self.t_last = None
        self.diverged = False

    def update(self, t: float, p_ne: ArrayLike, v_ne: ArrayLike, w: ArrayLike,
               c_ne: ArrayLike, dt_max: float = 0.04) -> NDArray[np.float64]:
        """One control step at sim time ``t``; ``w = [theta, phi]`` achieved [rad]."""
        dt = 0.0 if self.t_last is None else min(max(t - self.t_last, 0.0), dt_max)
        self.t_last = t
        p = np.asarray(p_ne, dtype=float) - self.origin
        v = np.asarray(v_ne, dtype=float)
        c = np.asarray(c_ne, dtype=float) - self.origin
        u = np.zeros(2)
        for k, name in enumerate(("x", "y")):
            if name not in self.axes:
                continue
            ax = self.x if name == "x" else self.y
            if dt > 0.0:
                u[k] = ax.step(dt, [p[k], v[k]], c[k], float(w[k]))
            else:
                ax.e = np.array([p[k], v[k]]) - (ax.x_r if ax.design.hedging else ax.x_i)
                ax.u_raw = float(-ax.W_x_hat @ np.array([p[k], v[k]])
                                 + ax.design.K_r(ax.s) * c[k])
                ax.u = float(np.clip(ax.u_raw, -ax.design.u_max, ax.design.u_max))
                u[k] = ax.u
            if abs(ax.e[0]) > ax.design.e_max:
                self.diverged = True
        return u

    def ideal_position(self) -> NDArray[np.float64]:
        """Position of the ideal reference model eq. (2.18) [m, NE] (for e^P, eq. 2.25)."""
        return self.origin + np.array([self.x.x_i[0], self.y.x_i[0]])

    def status(self) -> dict[str, object]:
        return {"origin": self.origin.tolist(), "diverged": self.diverged,
                "x": self.x.status(), "y": self.y.status()}

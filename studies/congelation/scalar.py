"""Thesis Ch. 3: congelation-of-variables adaptive tracking of a scalar plant (§3.5).

Plant, eq. (3.57): :math:`\\dot x = \\theta(t) x^2 + u`, tracking
:math:`x_r(t) = \\sin(0.1t) + 0.1\\sin(t)` with error :math:`e = x - x_r` (eq. 3.17).

Controllers (§3.5):

* :class:`ControllerA` -- eq. (3.55) with :math:`\\hat\\theta` from the projection (3.37)
  and :math:`\\hat\\delta` from eq. (3.53);
* :class:`ControllerB` -- eq. (3.22) with :math:`u_{rob} = 0`, projection (3.37);
* :class:`ControllerC` -- B with the sigma-modification (3.46).

:math:`\\theta(t)` is not given as numbers (Fig. 3.3); :class:`ThetaProfile` documents the
choice: mean :math:`\\ell_\\theta = 2`, a repeating stair with 0.1 s sampling (seeded
values) and two slow harmonics.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from fcc.adaptive.projection import smooth_projection
from studies.congelation.robust import sigma_modification

__all__ = [
    "E_LOG",
    "ControllerA",
    "ControllerB",
    "ControllerC",
    "ScalarResult",
    "ThetaProfile",
    "VARIANTS",
    "dynamics",
    "reference",
    "simulate",
]

E_LOG: float = math.e  # e_log, base of the natural logarithm (eq. 3.28)


# --------------------------------------------------------------------------- profile
@dataclass(frozen=True)
class ThetaProfile:
    """Time-varying parameter of §3.5 / Fig. 3.3 (our choice; the thesis gives no numbers).

    .. math::

        \\theta(t) = \\ell_\\theta + a_s\\, q(t) + \\sum_i a_i \\sin(w_i t + \\phi_i),
        \\qquad q(t) = v_{\\lfloor t/T_s \\rfloor \\bmod n}

    ``q`` is a repeating stair sequence (Simulink "Repeating Sequence Stair") of ``n``
    zero-mean values in [-1, 1] held for :math:`T_s` = 0.1 s each: it makes
    :math:`\\dot\\theta` unbounded (jumps). The harmonics are slow and persistent, so
    :math:`\\int|\\dot\\theta|` grows without bound. Time-average = :math:`\\ell_\\theta`.

    Attributes
    ----------
    stair_values : tuple of float
        :math:`v_0..v_{n-1}`, zero-mean.
    ell_theta : float
        Congealed constant / mean :math:`\\ell_\\theta` (= 2, open-loop unstable).
    a_stair : float
        Stair amplitude :math:`a_s`.
    harmonics : tuple of (amplitude, rad/s, phase rad)
        The slow components.
    stair_dt : float
        Stair sampling time :math:`T_s` [s] (0.1 s in §3.5).
    """

    stair_values: tuple[float, ...]
    ell_theta: float = 2.0
    a_stair: float = 1.0
    harmonics: tuple[tuple[float, float, float], ...] = ((0.5, 0.5, 0.0), (0.5, 0.2, 0.0))
    stair_dt: float = 0.1

    def __post_init__(self) -> None:
        if len(self.stair_values) == 0:
            raise ValueError("ThetaProfile: stair_values must not be empty")
        if not self.stair_dt > 0.0:
            raise ValueError(f"ThetaProfile: stair_dt = {self.stair_dt!r}, must be > 0")

    @classmethod
    def from_seed(
        cls,
        seed: int,
        n_stair: int = 10,
        a_stair: float = 1.0,
        harmonics: tuple[tuple[float, float, float], ...] = ((0.5, 0.5, 0.0), (0.5, 0.2, 0.0)),
        ell_theta: float = 2.0,
    ) -> ThetaProfile:
        """Draw the stair values from ``np.random.default_rng(seed)``, uniform in [-1, 1],
        re-centred to zero mean and re-scaled to peak 1."""
        rng = np.random.default_rng(seed)
        v = rng.uniform(-1.0, 1.0, n_stair)
        v = v - v.mean()
        v = v / np.max(np.abs(v))
        return cls(tuple(float(x) for x in v), ell_theta, a_stair, harmonics)

    def __call__(self, t: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
        """:math:`\\theta(t)` (scalar or vectorised)."""
        tt = np.asarray(t, dtype=float)
        # small offset so that t = k * T_s (a breakpoint) belongs to the step it starts
        k = np.floor(tt / self.stair_dt + 1e-9).astype(int) % len(self.stair_values)
        out = self.ell_theta + self.a_stair * np.asarray(self.stair_values)[k]
        for a, w, phi in self.harmonics:
            out = out + a * np.sin(w * tt + phi)
        return float(out) if np.ndim(out) == 0 else out

    @property
    def delta_bound(self) -> float:
        """Upper bound of :math:`\\delta_{\\Delta_\\theta} = \\sup|\\theta - \\ell_\\theta|`."""
        return self.a_stair * max(abs(v) for v in self.stair_values) + sum(
            abs(a) for a, _, _ in self.harmonics
        )

    def breakpoints(self, horizon: float) -> NDArray[np.float64]:
        """Stair switching times in [0, horizon], both ends included."""
        n = int(math.floor(horizon / self.stair_dt + 1e-9))
        tb = self.stair_dt * np.arange(n + 1)
        if tb[-1] < horizon - 1e-12:
            tb = np.append(tb, horizon)
        return tb


def reference(t: float) -> tuple[float, float]:
    """:math:`x_r(t) = \\sin(0.1t) + 0.1\\sin(t)` and its derivative (§3.5)."""
    return (
        math.sin(0.1 * t) + 0.1 * math.sin(t),
        0.1 * math.cos(0.1 * t) + 0.1 * math.cos(t),
    )


def dynamics(theta: float, x: float, u: float) -> float:
    """Plant, eq. (3.57): :math:`\\dot x = \\theta x^2 + u`."""
    return theta * x * x + u  # eq. (3.57)


# ----------------------------------------------------------------------- controllers
@dataclass(frozen=True)
class ControllerB:
    """Certainty-equivalence adaptive tracking, eq. (3.22) with :math:`u_{rob} = 0`.

    .. math::

        u = -k e - \\hat\\theta x^2 + \\dot x_r, \\qquad
        \\dot{\\hat\\theta} = \\mathrm{Proj}(\\hat\\theta, e x^2)

    Internal state ``xi = [theta_hat]``. Projection ball (eqs. 3.35-3.36): free while
    :math:`\\hat\\theta^2 < \\varepsilon_1`, kept in :math:`\\hat\\theta^2 \\le
    \\varepsilon_1 + \\delta_1`; defaults |θ̂| < 4 free, |θ̂| ≤ 5 hard (θ ∈ [-0.5, 4.5]
    for the baseline profile).
    """

    k: float = 0.01
    gamma_theta: float = 100.0
    eps1: float = 16.0
    delta1: float = 9.0
    theta_hat0: float = 0.0

    @property
    def xi0(self) -> NDArray[np.float64]:
        """Initial internal state."""
        return np.array([self.theta_hat0])

    def _phi_theta(self, e: float, x: float, theta_hat: float) -> float:
        return e * x * x  # Phi = e x^2, eq. (3.37)

    def control(self, t: float, x: float, xi: NDArray[np.float64]) -> float:
        """Control input u(t), eq. (3.22) with u_rob = 0."""
        x_r, x_r_dot = reference(t)
        e = x - x_r  # eq. (3.17)
        return -self.k * e - xi[0] * x * x + x_r_dot  # eq. (3.22)

    def derivative(self, t: float, x: float, xi: NDArray[np.float64]) -> NDArray[np.float64]:
        """:math:`\\dot\\xi`: the update law (3.37)."""
        e = x - reference(t)[0]
        Phi = self._phi_theta(e, x, xi[0])
        return smooth_projection(xi[:1], [Phi], self.eps1, self.delta1, self.gamma_theta)


@dataclass(frozen=True)
class ControllerC(ControllerB):
    """Controller B with the sigma-modification, eq. (3.46), inside the projection.

    .. math:: \\dot{\\hat\\theta} = \\mathrm{Proj}\\big(\\hat\\theta,\\;
        e x^2 - (\\sigma/\\gamma_\\theta)\\hat\\theta\\big)

    i.e. exactly :math:`\\gamma_\\theta e x^2 - \\sigma\\hat\\theta` (eq. 3.46) inside
    :math:`\\Omega_{\\ell_\\theta}`, with the same invariance guarantee (3.38) at the boundary.
    """

    sigma: float = 0.1

    def _phi_theta(self, e: float, x: float, theta_hat: float) -> float:
        # gamma Phi - sigma theta_hat = eq. (3.46), written as gamma * (Phi - sigma/gamma th)
        return float(sigma_modification(theta_hat, e * x * x, self.gamma_theta, self.sigma)[0]
                     / self.gamma_theta)


@dataclass(frozen=True)
class ControllerA:
    """Proposed congelation-of-variables tracking controller, eq. (3.55).

    .. math::

        u &= -k e - \\hat\\theta x^2 - \\hat\\delta\\tanh(\\lambda e) x^2
             - \\hat\\delta \\frac{2}{\\lambda e_{log}} e + \\dot x_r \\\\
        \\dot{\\hat\\theta} &= \\mathrm{Proj}(\\hat\\theta, e x^2) \\\\
        \\dot{\\hat\\delta} &= \\gamma_\\delta\\, e\\Big(\\frac{2}{\\lambda e_{log}} e
             + x^2\\tanh(\\lambda e)\\Big)

    Eq. (3.55) as printed omits the factor e in the :math:`u_{add}` term; we use
    :math:`u_{add} = -\\hat\\delta\\,2e/(\\lambda e_{log})` of eq. (3.32), the form the
    proof of (3.56) and the regressor of (3.53) require. Internal state
    ``xi = [theta_hat, delta_hat]``. :math:`\\hat\\delta` is non-decreasing
    (:math:`e\\tanh(\\lambda e) \\ge 0`); ``delta_proj = (eps, delta)`` projects it too
    (Remark 13), ``None`` leaves it free (the default, as eq. 3.53 is printed).
    """

    k: float = 0.01
    gamma_theta: float = 100.0
    gamma_delta: float = 100.0
    lam: float = 10.0
    eps1: float = 16.0
    delta1: float = 9.0
    delta_proj: tuple[float, float] | None = None
    theta_hat0: float = 0.0
    delta_hat0: float = 0.0

    @property
    def xi0(self) -> NDArray[np.float64]:
        """Initial internal state."""
        return np.array([self.theta_hat0, self.delta_hat0])

    def control(self, t: float, x: float, xi: NDArray[np.float64]) -> float:
        """Control input u(t), eq. (3.55)."""
        x_r, x_r_dot = reference(t)
        e = x - x_r
        theta_hat, delta_hat = xi[0], xi[1]
        c = 2.0 / (self.lam * E_LOG)
        return (
            -self.k * e
            - theta_hat * x * x
            - delta_hat * math.tanh(self.lam * e) * x * x  # u_rob, eq. (3.25)
            - delta_hat * c * e  # u_add, eq. (3.32)
            + x_r_dot
        )  # eq. (3.55)

    def derivative(self, t: float, x: float, xi: NDArray[np.float64]) -> NDArray[np.float64]:
        """:math:`\\dot\\xi`: update laws (3.37) and (3.53)."""
        e = x - reference(t)[0]
        theta_hat_dot = smooth_projection(
            xi[:1], [e * x * x], self.eps1, self.delta1, self.gamma_theta
        )  # eq. (3.37)
        Phi_delta = e * (2.0 / (self.lam * E_LOG) * e + x * x * math.tanh(self.lam * e))
        if self.delta_proj is None:
            delta_hat_dot = self.gamma_delta * Phi_delta  # eq. (3.53)
        else:
            delta_hat_dot = smooth_projection(
                xi[1:2], [Phi_delta], *self.delta_proj, self.gamma_delta
            )[0]
        return np.array([theta_hat_dot[0], delta_hat_dot])


ScalarController = ControllerA | ControllerB


# ------------------------------------------------------------------------ simulation
@dataclass(frozen=True)
class ScalarResult:
    """Logged run on a uniform grid (arrays, shape (N,) or (N, n_xi))."""

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    x_r: NDArray[np.float64]
    e: NDArray[np.float64]
    u: NDArray[np.float64]
    xi: NDArray[np.float64]
    theta: NDArray[np.float64]
    nfev: int = field(default=0)


def simulate(
    theta: ThetaProfile | Callable[[float], float],
    controller: ScalarController,
    horizon: float,
    *,
    x0: float = 0.0,
    dt_log: float = 0.01,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "RK45",
) -> ScalarResult:
    """Integrate plant (3.57) in closed loop with ``controller`` over [0, horizon].

    The stair of :math:`\\theta` is discontinuous every 0.1 s, so the solver is restarted
    on each stair interval (no step straddles a jump); within an interval the vector field
    is smooth. Tolerances: see the convergence test in ``tests/studies/congelation``.

    Returns
    -------
    ScalarResult
        Samples every ``dt_log`` s (``horizon`` should be a multiple of ``dt_log``).
    """
    n_log = int(round(horizon / dt_log))
    t_log = dt_log * np.arange(n_log + 1)
    if isinstance(theta, ThetaProfile):
        tb = theta.breakpoints(horizon)
    else:
        tb = np.array([0.0, horizon])
    n_xi = controller.xi0.shape[0]

    def rhs(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        x, xi = z[0], z[1:]
        u = controller.control(t, x, xi)
        out = np.empty(1 + n_xi)
        out[0] = dynamics(theta(t), x, u)  # eq. (3.57)
        out[1:] = controller.derivative(t, x, xi)
        return out

    z = np.concatenate([[x0], controller.xi0])
    Z = np.empty((n_log + 1, 1 + n_xi))
    Z[0] = z
    nfev = 0
    for t0, t1 in zip(tb[:-1], tb[1:], strict=True):
        # log samples in [t0, t1), plus t1 itself to carry the state to the next interval
        i0 = int(np.searchsorted(t_log, t0 - 1e-9, side="left"))
        i1 = int(np.searchsorted(t_log, t1 - 1e-9, side="left"))
        t_eval = np.clip(np.append(t_log[i0:i1], t1), t0, t1)
        sol = solve_ivp(rhs, (t0, t1), z, method=method, rtol=rtol, atol=atol, t_eval=t_eval)
        if not sol.success:
            raise RuntimeError(f"simulate: solver failed on [{t0}, {t1}]: {sol.message}")
        nfev += sol.nfev
        Z[i0:i1] = sol.y.T[: i1 - i0]
        z = sol.y[:, -1]
    # the last log sample (t = horizon) is the final state
    Z[-1] = z
    x = Z[:, 0]
    xi = Z[:, 1:]
    ref = np.array([reference(tk)[0] for tk in t_log])
    u = np.array([controller.control(tk, xk, xik) for tk, xk, xik in
                  zip(t_log, x, xi, strict=True)])
    th = np.asarray(theta(t_log)) if isinstance(theta, ThetaProfile) else np.array(
        [theta(tk) for tk in t_log])
    return ScalarResult(t_log, x, ref, x - ref, u, xi, th, nfev)


#: Profiles for the sensitivity study of Table 3.1 (our choices; see docs/congelation.md).
VARIANTS: dict[str, ThetaProfile] = {
    # stair in [-1, 1] (10 seeded values, 1 s period) + 0.5 sin(0.5 t) + 0.5 sin(0.2 t)
    "baseline": ThetaProfile.from_seed(0),
    # fast part dominates: stair amplitude 2
    "fast": ThetaProfile.from_seed(0, a_stair=2.0),
    # slow part dominates: stair amplitude 0.5, harmonics 1.0 each
    "slow": ThetaProfile.from_seed(0, a_stair=0.5, harmonics=((1.0, 0.5, 0.0), (1.0, 0.2, 0.0))),
    # baseline with another seed for the stair values
    "seed1": ThetaProfile.from_seed(1),
}

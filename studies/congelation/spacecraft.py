"""Thesis Ch. 4: spacecraft attitude-rate control with time-varying inertia (§4.5).

Non-rigid body, eq. (4.1): :math:`J\\dot\\omega = -\\dot J\\omega - S(\\omega)J\\omega + u`
with :math:`J(t) = J_0 + J_1(t)` (eq. 4.41), :math:`J_0` of eq. (4.42).

* :class:`DetumblingController` -- motion-to-rest, eqs. (4.10), (4.12).
* :class:`TrackingController` -- motion-to-motion, eq. (4.20) with
  :math:`u_{ad} = -W\\hat\\theta` (4.21), update law (4.23) with projection (3.37), and
  ``variant`` "A" (robust term 4.35), "B" (:math:`u_{rob} = 0`) or "C" (B +
  sigma-modification 3.46).

:math:`J_1(t)` is not given as numbers; :class:`Appendage` documents the choice: a point
mass on an articulated appendage whose position oscillates sinusoidally (the "sinusoidal
mass displacement" of §4.5, after Thakur et al. [126, §V.A]).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from fcc.adaptive.projection import smooth_projection
from studies.congelation.robust import abs_elementwise, plus

__all__ = [
    "J0_THESIS",
    "Appendage",
    "DetumblingController",
    "InertiaProfile",
    "SpacecraftResult",
    "TrackingController",
    "dynamics",
    "omega_d",
    "regressor",
    "skew",
    "simulate",
    "theta_of",
    "VARIANTS",
]

# eq. (4.42) prints J0[1,2] = 1.45 and J0[2,1] = 1.4; an inertia matrix is symmetric, so
# we take the symmetric part (the nearest symmetric matrix): 1.425 in both places.
_J0_PRINTED = np.array([[20.0, 1.2, 0.9], [1.2, 17.0, 1.45], [0.9, 1.4, 15.0]])
J0_THESIS: NDArray[np.float64] = 0.5 * (_J0_PRINTED + _J0_PRINTED.T)  # kg m^2

# theta = [J11, J12, J13, J22, J23, J33] (§4.4.1): J = sum_i theta_i E_i
_IDX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_E = np.zeros((6, 3, 3))
for _i, (_r, _c) in enumerate(_IDX):
    _E[_i, _r, _c] = 1.0
    _E[_i, _c, _r] = 1.0


def skew(a: ArrayLike) -> NDArray[np.float64]:
    """:math:`S(a)` with :math:`S(a)b = a \\times b` (§4.2)."""
    x, y, z = np.asarray(a, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise a x b for a of shape (..., 3), b of shape (3,) (faster than np.cross)."""
    return np.stack(
        [a[..., 1] * b[2] - a[..., 2] * b[1],
         a[..., 2] * b[0] - a[..., 0] * b[2],
         a[..., 0] * b[1] - a[..., 1] * b[0]], axis=-1)


def theta_of(J: ArrayLike) -> NDArray[np.float64]:
    """Unique parameters :math:`\\theta = [J_{11}, J_{12}, J_{13}, J_{22}, J_{23}, J_{33}]`."""
    Jm = np.asarray(J, dtype=float)
    return np.array([Jm[r, c] for r, c in _IDX])


def regressor(omega: ArrayLike, omega_d_dot: ArrayLike) -> NDArray[np.float64]:
    """Regressor :math:`W(\\omega, \\dot\\omega_d) \\in \\mathbb{R}^{3\\times 6}`, eq. (4.16).

    .. math:: W(\\omega, \\dot\\omega_d)\\,\\theta = S(J\\omega)\\omega - J\\dot\\omega_d

    Column i is :math:`(E_i\\omega)\\times\\omega - E_i\\dot\\omega_d`, with
    :math:`J = \\sum_i \\theta_i E_i` (the Jacobian of the right side w.r.t. θ).
    """
    w = np.asarray(omega, dtype=float)
    wdd = np.asarray(omega_d_dot, dtype=float)
    Ew = _E @ w  # (6, 3)
    return (_cross(Ew, w) - _E @ wdd).T  # eq. (4.16)


@dataclass(frozen=True)
class Appendage:
    """Sinusoidal mass displacement of an appendage: :math:`J_1(t)` of eq. (4.41).

    .. math::

        \\rho(t) = \\rho_0 + a\\sin(\\Omega t)\\,\\hat n, \\qquad
        J_1(t) = m\\big(\\|\\rho\\|^2 I - \\rho\\rho^T\\big)

    A point mass m [kg] at :math:`\\rho(t)` [m] from the centre of mass (body frame),
    oscillating with amplitude a [m] and rate :math:`\\Omega` [rad/s] along
    :math:`\\hat n`. :math:`J_1 \\succeq 0`, so :math:`J \\succ 0` for all t.
    """

    m: float = 5.0
    rho0: tuple[float, float, float] = (1.0, 0.3, 0.2)
    n_hat: tuple[float, float, float] = (1.0, 0.0, 0.0)
    a: float = 0.5
    Omega: float = 0.5

    def rho(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position and velocity of the mass [m, m/s]."""
        n = np.asarray(self.n_hat) / np.linalg.norm(self.n_hat)
        r = np.asarray(self.rho0) + self.a * np.sin(self.Omega * t) * n
        rd = self.a * self.Omega * np.cos(self.Omega * t) * n
        return r, rd

    def J1(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:math:`J_1(t)` and :math:`\\dot J_1(t)` [kg m^2, kg m^2/s]."""
        r, rd = self.rho(t)
        J1 = self.m * (float(r @ r) * np.eye(3) - np.outer(r, r))
        J1d = self.m * (2.0 * float(r @ rd) * np.eye(3) - np.outer(rd, r) - np.outer(r, rd))
        return J1, J1d

    @property
    def period(self) -> float:
        """Period of :math:`J_1` [s]."""
        return 2.0 * np.pi / self.Omega


@dataclass(frozen=True)
class InertiaProfile:
    """:math:`J(t) = J_0 + J_1(t)`, eq. (4.41), with the bounds the controllers use."""

    J0: NDArray[np.float64] = field(default_factory=lambda: J0_THESIS.copy())
    appendage: Appendage = field(default_factory=Appendage)

    def __call__(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:math:`J(t)` and :math:`\\dot J(t)`."""
        J1, J1d = self.appendage.J1(t)
        return self.J0 + J1, J1d

    @cached_property
    def _grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ts = np.linspace(0.0, self.appendage.period, 4001)
        Js, Jds = zip(*(self(t) for t in ts), strict=True)
        return np.array(Js), np.array(Jds)

    @cached_property
    def ell_J(self) -> NDArray[np.float64]:
        """Congealed inertia :math:`\\ell_J` = time-average of J over one period."""
        return self._grid[0][:-1].mean(axis=0)

    @cached_property
    def Delta_J_max(self) -> NDArray[np.float64]:
        """:math:`|\\Delta_J|^{max}_{ij} = \\sup_t |J_{ij} - \\ell_{J,ij}|` (§4.4.2)."""
        return np.max(np.abs(self._grid[0] - self.ell_J), axis=0)

    @cached_property
    def J_dot_max(self) -> NDArray[np.float64]:
        """:math:`|\\dot J|^{max}_{ij} = \\sup_t |\\dot J_{ij}|` (§4.4.2)."""
        return np.max(np.abs(self._grid[1]), axis=0)

    @cached_property
    def sigma(self) -> float:
        """:math:`\\sigma = \\max_t \\bar\\sigma(\\dot J)` (largest singular value, §4.3.2)."""
        return float(np.max(np.linalg.norm(self._grid[1], ord=2, axis=(1, 2))))

    @cached_property
    def remark18_margin(self) -> float:
        """:math:`\\max_t \\lambda_{max}(-\\tfrac12\\dot J)`: K_v = k I satisfies
        Remark 18 (:math:`K_v > -\\tfrac12\\dot J`) only if k exceeds this."""
        return float(np.max(np.linalg.eigvalsh(-0.5 * self._grid[1])))


def dynamics(J: NDArray[np.float64], J_dot: NDArray[np.float64], omega: NDArray[np.float64],
             u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Non-rigid body, eq. (4.1): :math:`\\dot\\omega = J^{-1}(-\\dot J\\omega -
    \\omega\\times J\\omega + u)` [rad/s^2]."""
    return np.linalg.solve(J, -J_dot @ omega - _cross(omega, J @ omega) + u)  # eq. (4.1)


def omega_d(t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:math:`\\omega_d = s(t)[1\\,1\\,1]^T`, :math:`s = 2\\sin(0.1t) + 0.1\\sin t` (§4.5.2)."""
    s = 2.0 * np.sin(0.1 * t) + 0.1 * np.sin(t)
    sd = 0.2 * np.cos(0.1 * t) + 0.1 * np.cos(t)
    return np.full(3, s), np.full(3, sd)


@dataclass(frozen=True)
class DetumblingController:
    """Adaptive detumbling (motion-to-rest), eqs. (4.10) and (4.12).

    .. math:: u = -K_v\\omega - \\frac{\\hat\\sigma}{2}\\omega, \\qquad
        \\dot{\\hat\\sigma} = \\gamma\\,\\omega^T\\omega

    Internal state ``xi = [sigma_hat]``. Needs no inertia knowledge (Remark 15).
    """

    K_v: NDArray[np.float64] = field(default_factory=lambda: 0.1 * np.eye(3))
    gamma: float = 10.0
    sigma_hat0: float = 0.0

    @property
    def xi0(self) -> NDArray[np.float64]:
        """Initial internal state."""
        return np.array([self.sigma_hat0])

    def control(self, t: float, omega: NDArray[np.float64], xi: NDArray[np.float64]
                ) -> NDArray[np.float64]:
        """Torque u [N m], eq. (4.10)."""
        return -self.K_v @ omega - 0.5 * xi[0] * omega  # eq. (4.10)

    def derivative(self, t: float, omega: NDArray[np.float64], xi: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        """:math:`\\dot{\\hat\\sigma}`, eq. (4.12)."""
        return np.array([self.gamma * float(omega @ omega)])  # eq. (4.12)


@dataclass(frozen=True)
class TrackingController:
    """Adaptive angular-velocity tracking (motion-to-motion), §4.4 / §4.5.2.

    .. math::

        u &= -k e - W\\hat\\theta + u_{rob}, \\qquad e = \\omega - \\omega_d
            \\quad \\text{(4.14, 4.20, 4.21)} \\\\
        u_{rob} &= -M e - \\mathrm{diag}(\\tanh(\\lambda e))\\big(M\\omega_d^+
            + |\\Delta_J|^{max}\\dot\\omega_d^+\\big), \\quad
            M = S(\\omega_d)^+|\\Delta_J|^{max} + \\tfrac12|\\dot J|^{max}
            \\quad \\text{(4.35)} \\\\
        \\dot{\\hat\\theta} &= \\mathrm{Proj}(\\hat\\theta, W^T e - (\\sigma/\\gamma)\\hat\\theta)
            \\quad \\text{(4.23 with 3.37; } \\sigma = 0 \\text{ for A, B)}

    Eq. (4.23) prints :math:`\\Gamma_\\theta W e`; the dimensions (W is 3x6) and the proof
    (cancelling :math:`e^T W\\tilde\\theta`) need :math:`\\Gamma_\\theta W^T e`.
    ``Delta_J_max`` and ``J_dot_max`` are the known bounds of §4.4.2 (only A uses them).
    Projection ball: free while :math:`\\|\\hat\\theta\\| < 40` kg m², hard limit 50 kg m²
    (:math:`\\|\\ell_\\theta\\| \\approx 31` kg m² for the default profile).
    """

    variant: str = "A"
    k: float = 100.0
    gamma: float = 1000.0  # Gamma_theta = gamma * I_6
    lam: float = 10.0
    sigma: float = 10.0  # used by variant C only
    eps1: float = 40.0**2
    delta1: float = 50.0**2 - 40.0**2
    Delta_J_max: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 3)))
    J_dot_max: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 3)))
    theta_hat0: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        if self.variant not in ("A", "B", "C"):
            raise ValueError(f"TrackingController: variant = {self.variant!r}, "
                             "must be 'A', 'B' or 'C'")

    @property
    def xi0(self) -> NDArray[np.float64]:
        """Initial internal state :math:`\\hat\\theta(0)`."""
        return np.array(self.theta_hat0, dtype=float)

    def u_rob(self, e: NDArray[np.float64], w_d: NDArray[np.float64],
              w_d_dot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Robust term, eq. (4.35) (zero for variants B and C)."""
        if self.variant != "A":
            return np.zeros(3)
        DJ = abs_elementwise(self.Delta_J_max)
        M = plus(skew(w_d)) @ DJ + 0.5 * abs_elementwise(self.J_dot_max)
        return -M @ e - np.tanh(self.lam * e) * (M @ plus(w_d) + DJ @ plus(w_d_dot))  # (4.35)

    def control(self, t: float, omega: NDArray[np.float64], xi: NDArray[np.float64]
                ) -> NDArray[np.float64]:
        """Torque u [N m], eq. (4.20)."""
        w_d, w_d_dot = omega_d(t)
        e = omega - w_d  # eq. (4.14)
        W = regressor(omega, w_d_dot)  # eq. (4.16)
        return -self.k * e - W @ xi + self.u_rob(e, w_d, w_d_dot)  # eqs. (4.20), (4.21)

    def derivative(self, t: float, omega: NDArray[np.float64], xi: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        """:math:`\\dot{\\hat\\theta}`, eq. (4.23) with projection (3.37)."""
        w_d, w_d_dot = omega_d(t)
        Phi = regressor(omega, w_d_dot).T @ (omega - w_d)  # W^T e, eq. (4.23)
        if self.variant == "C":
            Phi = Phi - (self.sigma / self.gamma) * xi  # sigma-modification, eq. (3.46)
        return smooth_projection(xi, Phi, self.eps1, self.delta1, self.gamma)


SpacecraftController = DetumblingController | TrackingController


@dataclass(frozen=True)
class SpacecraftResult:
    """Logged run on a uniform grid."""

    t: NDArray[np.float64]
    omega: NDArray[np.float64]  # (N, 3) rad/s
    omega_d: NDArray[np.float64]  # (N, 3) rad/s (zeros for detumbling)
    e: NDArray[np.float64]  # (N, 3) rad/s
    u: NDArray[np.float64]  # (N, 3) N m
    xi: NDArray[np.float64]  # (N, n_xi)
    J: NDArray[np.float64]  # (N, 3, 3)
    J_dot: NDArray[np.float64]  # (N, 3, 3)
    nfev: int = 0


def simulate(
    inertia: InertiaProfile,
    controller: SpacecraftController,
    horizon: float,
    omega0: ArrayLike,
    *,
    dt_log: float = 0.01,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "RK45",
) -> SpacecraftResult:
    """Integrate eq. (4.1) in closed loop with ``controller`` over [0, horizon].

    The vector field is smooth (sinusoidal :math:`J_1`), so one adaptive solve; the
    tolerance is justified by the convergence test in ``tests/studies/congelation``.
    """
    n_log = int(round(horizon / dt_log))
    t_log = dt_log * np.arange(n_log + 1)
    t_log[-1] = horizon
    tracking = isinstance(controller, TrackingController)

    def rhs(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        w, xi = z[:3], z[3:]
        J, J_dot = inertia(t)
        u = controller.control(t, w, xi)
        return np.concatenate([dynamics(J, J_dot, w, u), controller.derivative(t, w, xi)])

    z0 = np.concatenate([np.asarray(omega0, dtype=float), controller.xi0])
    sol = solve_ivp(rhs, (0.0, horizon), z0, method=method, rtol=rtol, atol=atol, t_eval=t_log)
    if not sol.success:
        raise RuntimeError(f"simulate: solver failed: {sol.message}")
    w = sol.y[:3].T
    xi = sol.y[3:].T
    wd = np.array([omega_d(t)[0] for t in t_log]) if tracking else np.zeros_like(w)
    u = np.array([controller.control(t, wk, xk) for t, wk, xk in zip(t_log, w, xi, strict=True)])
    JJ = [inertia(t) for t in t_log]
    return SpacecraftResult(t_log, w, wd, w - wd, u, xi,
                            np.array([j for j, _ in JJ]), np.array([jd for _, jd in JJ]),
                            sol.nfev)


#: Appendage profiles for the sensitivity study of Table 4.1 (our choices).
VARIANTS: dict[str, InertiaProfile] = {
    # 5 kg at (1, 0.3, 0.2) m, +-0.5 m along x at 1 rad/s: J22, J33 vary by +-5.6 kg m^2
    "baseline": InertiaProfile(appendage=Appendage(Omega=1.0)),
    "slow": InertiaProfile(appendage=Appendage(Omega=0.5)),
    "fast": InertiaProfile(appendage=Appendage(Omega=2.0)),
    # 10 kg, +-1 m at 2 rad/s: J22, J33 vary by +-25 kg m^2, |dJ/dt| up to 55 kg m^2/s
    "heavy": InertiaProfile(appendage=Appendage(m=10.0, a=1.0, Omega=2.0)),
}

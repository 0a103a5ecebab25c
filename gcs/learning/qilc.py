"""Quadratically optimal (norm-optimal) input update, thesis §8.5.4 and §9.2.3.

Per axis, with the disturbance estimate \\hat D_j, the predicted next error (eq. 9.5)
``E_hat(U) = F U - Y_d + D_hat`` and the cost (eq. 9.6, eq. 8.33 with W_u)::

    J(U) = E_hat^T W_e E_hat + U^T W_u U + (U - U_j)^T W_du (U - U_j)

is minimised, optionally subject to the input-acceleration bounds (eq. 9.7-9.9)::

    Udd_low <= Z_u U <= Udd_high,   Z_u = second central difference / t_ilc^2.

Unconstrained: ``(F^T W_e F + W_u + W_du) U = F^T W_e (Y_d - D_hat) + W_du U_j`` (Cholesky,
factored once).  Constrained, only when the unconstrained optimum violates a bound: a
primal-dual active-set method on the dual (Schur complement ``S = G M^-1 G^T`` precomputed
once), verified against the KKT conditions; if it cycles, an interior point
(:mod:`gcs.learning.ipm`) with a polish on its active set; a cvxpy problem (built once, DPP
Parameters) as the last fallback or on request.  ``solver="banded"`` (the default) runs the
same method in O(N) on the banded KKT system of a rational realisation of F
(:mod:`gcs.learning.banded`, :mod:`gcs.learning.qp_banded`), and falls back to the dense
active set if F has no low-order realisation.  Constraint rows are scaled to integer stencils
``[1, -2, 1]`` and divided by the bound magnitude, so tolerances are relative to the bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import scipy.linalg as sla

from .banded import rational_realisation
from .ipm import interior_point
from .qp_banded import BandedQP, QPResult, active_set_update

__all__ = ["QILCWeights", "AccelBounds", "QILCUpdater", "second_difference", "QPResult"]

Solver = Literal["banded", "active_set", "cvxpy", "osqp"]
SOLVERS = ("banded", "active_set", "cvxpy", "osqp")


def second_difference(N: int, t_ilc: float = 1.0) -> np.ndarray:
    """Z_u of eq. (9.9), shape (N-2, N): rows ``[1, -2, 1] / t_ilc^2``."""
    if N < 3:
        raise ValueError(f"N = {N}, must be >= 3 for a second difference")
    Z = np.zeros((N - 2, N))
    i = np.arange(N - 2)
    Z[i, i] = 1.0
    Z[i, i + 1] = -2.0
    Z[i, i + 2] = 1.0
    return Z / t_ilc**2


@dataclass(frozen=True)
class QILCWeights:
    """Weights of eq. (9.6) as multiples of the identity (Table 9.1: W_e = I, W_du = 0.01 I)."""

    W_e: float = 1.0
    W_du: float = 0.01
    W_u: float = 0.0

    def __post_init__(self) -> None:
        if not self.W_e > 0:
            raise ValueError(f"W_e = {self.W_e}, must be > 0")
        if self.W_du < 0 or self.W_u < 0:
            raise ValueError(f"W_du = {self.W_du}, W_u = {self.W_u}: must be >= 0")


@dataclass(frozen=True)
class AccelBounds:
    """Input-acceleration bounds of eq. (9.7) [unit of u / s^2], scalars for every sample."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not self.low < self.high:
            raise ValueError(f"AccelBounds: low = {self.low} must be < high = {self.high}")


class QILCUpdater:
    """Minimiser of eq. (9.6) for one axis, factored once for a fixed F and weights.

    Parameters
    ----------
    F : ndarray (N, N)
        Lifted matrix of the axis (eq. 8.14).
    t_ilc : float
        Sampling time [s] (for Z_u).
    weights : QILCWeights
    bounds : AccelBounds or None
    solver : {"banded", "active_set", "cvxpy", "osqp"}
        Constrained solver; ``"active_set"`` (dense, the reference) falls back to cvxpy
        (CLARABEL) if its KKT check fails; ``"banded"`` is the same method in O(N) and
        becomes ``"active_set"`` if F has no rational realisation (``self.banded is None``).
    tol : float
        Feasibility tolerance on the scaled constraints (relative to the bound).
    """

    def __init__(self, F: np.ndarray, t_ilc: float, weights: QILCWeights = QILCWeights(),
                 bounds: AccelBounds | None = None, solver: Solver = "banded",
                 tol: float = 1e-9) -> None:
        F = np.array(F, dtype=float)
        if F.ndim != 2 or F.shape[0] != F.shape[1]:
            raise ValueError(f"F must be square; got shape {F.shape}")
        if solver not in SOLVERS:
            raise ValueError(f"solver = {solver!r}, must be one of {', '.join(SOLVERS)}")
        self.F = F
        self.N = F.shape[0]
        self.t_ilc = float(t_ilc)
        self.weights = weights
        self.bounds = bounds
        self.solver = solver
        self.tol = tol
        w = weights
        self._k, self.lo, self.hi = None, 0.0, 0.0
        if bounds is not None:
            scale = max(abs(bounds.low), abs(bounds.high))
            # G U in [lo, hi]: Z_u t^2 (integer stencil) divided by |bound| t^2
            self._k = 1.0 / (scale * self.t_ilc**2)
            self.lo = bounds.low / scale
            self.hi = bounds.high / scale
        self._W = None  # M^-1 G^T
        self._S = None  # G M^-1 G^T
        self._cvx = None
        self.banded: BandedQP | None = None
        if solver == "banded":
            h = F[:, 0]
            toeplitz = np.array_equal(F, sla.toeplitz(h, np.zeros_like(h)))
            rat = rational_realisation(h) if toeplitz and self.N >= 8 else None
            if rat is None:
                self.solver = "active_set"
            else:
                self.banded = BandedQP(rat, self.N, w.W_e, w.W_u + w.W_du, w.W_du, self._k,
                                       self.lo, self.hi, tol)

    @cached_property
    def M(self) -> np.ndarray:
        """``F^T W_e F + W_u + W_du`` (Hessian of eq. 9.6 / 2), dense, built on first use."""
        w = self.weights
        return w.W_e * (self.F.T @ self.F) + (w.W_u + w.W_du) * np.eye(self.N)

    @cached_property
    def _chol(self):
        return sla.cho_factor(self.M, lower=False)

    @cached_property
    def G(self) -> np.ndarray:
        """Scaled second difference (dense), built on first use."""
        if self._k is None:
            raise AttributeError("G: the updater has no bounds")
        return second_difference(self.N) * self._k

    # ---------------------------------------------------------------- unconstrained
    def rhs(self, U_j: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``q = F^T W_e (Y_d - D_hat) + W_du U_j`` (``target = Y_d - D_hat``)."""
        return self.weights.W_e * (self.F.T @ target) + self.weights.W_du * U_j

    def unconstrained(self, U_j: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Closed-form minimiser of eq. (9.6) (Cholesky solve of the normal equations)."""
        return sla.cho_solve(self._chol, self.rhs(U_j, target), check_finite=False)

    def cost(self, U: np.ndarray, U_j: np.ndarray, target: np.ndarray) -> float:
        """J(U) of eq. (9.6) (with W_u U^T U, eq. 8.33)."""
        w = self.weights
        E_hat = self.F @ U - target  # eq. (9.5): F U - Y_d + D_hat
        dU = U - U_j
        return float(w.W_e * E_hat @ E_hat + w.W_u * U @ U + w.W_du * dU @ dU)

    def violation(self, U: np.ndarray) -> float:
        """Largest violation of the scaled bounds (0 if feasible or unconstrained)."""
        if self.bounds is None:
            return 0.0
        g = self.G @ U
        return float(max(0.0, np.max(g - self.hi), np.max(self.lo - g)))

    # ---------------------------------------------------------------- constrained
    def solve(self, U_j: np.ndarray, target: np.ndarray,
              warm: tuple[np.ndarray, np.ndarray] | None = None) -> QPResult:
        """Minimise eq. (9.6) subject to eq. (9.7) if bounds are set.

        ``warm``: an active set (e.g. ``QPResult.active_set`` of the previous update) to start
        the active-set method from; the KKT check makes the result independent of it (the
        optimum is unique since M > 0).
        """
        U_j = np.asarray(U_j, dtype=float)
        target = np.asarray(target, dtype=float)
        if self.banded is not None:
            return self.banded.solve(U_j, target, warm)
        U0 = self.unconstrained(U_j, target)
        v0 = self.violation(U0)
        if self.bounds is None or v0 <= self.tol:
            return QPResult(U0, False, "closed_form", 0, v0)
        if self.solver == "active_set":
            res = self._active_set(U0, warm)
            if res is None:
                res = self._ipm(U0, self.rhs(U_j, target))
            if res is not None:
                return res
        return self._cvxpy(U_j, target, "OSQP" if self.solver == "osqp" else "CLARABEL")

    def _precompute(self) -> None:
        if self._S is None:
            self._W = sla.cho_solve(self._chol, self.G.T)
            self._S = self.G @ self._W

    def _active_set(self, U0: np.ndarray, warm=None, max_iter: int = 15) -> QPResult | None:
        """Primal-dual active set (semismooth Newton) on the dual of the box-constrained QP.

        Stationarity ``M U - q + G^T lam = 0`` gives ``U = U0 - W lam`` and
        ``G U = g0 - S lam``; ``lam > 0`` on the upper, ``< 0`` on the lower active set.
        """
        self._precompute()
        S, W = self._S, self._W
        g0 = self.G @ U0
        n = g0.shape[0]
        if warm is not None:
            up, dn = warm
        else:
            up = g0 > self.hi
            dn = g0 < self.lo
        lam = np.zeros(n)
        n_iter = 0
        changes: list[int] = []
        for n_iter in range(1, max_iter + 1):  # noqa: B007 (count reported)
            A = up | dn
            b = np.where(up, self.hi, self.lo)
            lam = np.zeros(n)
            if A.any():
                SAA = S[np.ix_(A, A)]
                lam[A] = sla.solve(SAA, g0[A] - b[A], assume_a="pos")
            g = g0 - S[:, A] @ lam[A]
            up, dn, state = active_set_update(up, dn, lam, g, self.lo, self.hi, self.tol,
                                              changes)
            if state == "done":
                break
            if state == "cycling":
                return None
        else:
            return None
        A = up | dn
        U = U0 - W[:, A] @ lam[A]
        viol = self.violation(U)
        eps = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
        dual_ok = np.all(lam[up] >= -eps) and np.all(lam[dn] <= eps)
        if viol > self.tol or not dual_ok:
            return None
        return QPResult(U, True, "active_set", n_iter, viol, (up, dn))

    def _ipm(self, U0: np.ndarray, q: np.ndarray, max_iter: int = 60) -> QPResult | None:
        """Interior point (:func:`gcs.learning.ipm.interior_point`), then a polish.

        The polish solves the equality-constrained QP on the active set the multipliers
        identify (Schur complement); it is kept if it satisfies the KKT conditions,
        otherwise the active-set method finishes from that set, else the interior solution
        is returned.
        """
        ip = interior_point(self.M, self.G, self.lo, self.hi, U0, q, max_iter)
        if ip is None:
            return None
        G, n, it = self.G, self.G.shape[0], ip.iterations
        U, s1, s2, z1, z2 = ip.U, ip.s1, ip.s2, ip.z1, ip.z2
        # polish on the active set identified by the multipliers
        self._precompute()
        # active: multiplier dominates the slack, or the row sits on its bound
        up, dn = (z1 > s1) | (s1 < 1e-8), (z2 > s2) | (s2 < 1e-8)
        dn &= ~up
        A = up | dn
        b = np.where(up, self.hi, self.lo)
        g0 = G @ U0
        lam = np.zeros(n)
        try:
            lam[A] = sla.solve(self._S[np.ix_(A, A)], g0[A] - b[A], assume_a="pos")
            Up = U0 - self._W[:, A] @ lam[A]
            eps = 1e-7 * max(1.0, float(np.max(np.abs(lam))))  # KKT sign, to IPM accuracy
            ok = (self.violation(Up) <= self.tol and np.all(lam[up] >= -eps)
                  and np.all(lam[dn] <= eps))
        except (np.linalg.LinAlgError, ValueError):
            ok = False
        if ok:
            return QPResult(Up, True, "ipm+polish", it, self.violation(Up), (up, dn))
        # degenerate rows make the multiplier test ambiguous: let the active-set method
        # finish from the interior point's active set (usually one or two iterations)
        res = self._active_set(U0, (up, dn))
        if res is not None:
            return QPResult(res.U, True, "ipm+active_set", it + res.iterations,
                            res.max_violation, res.active_set)
        return QPResult(U, True, "ipm", it, self.violation(U), (up, dn))

    def _build_cvxpy(self):
        import cvxpy as cp

        N = self.N
        U = cp.Variable(N)
        target = cp.Parameter(N)
        U_prev = cp.Parameter(N)
        w = self.weights
        obj = w.W_e * cp.sum_squares(self.F @ U - target) + w.W_du * cp.sum_squares(U - U_prev)
        if w.W_u:
            obj = obj + w.W_u * cp.sum_squares(U)
        # scaled constraints: integer stencil, bounds relative to |bound|
        Zs = second_difference(N)
        k = 1.0 / (max(abs(self.bounds.low), abs(self.bounds.high)) * self.t_ilc**2)
        cons = [k * (Zs @ U) <= self.hi, k * (Zs @ U) >= self.lo]
        prob = cp.Problem(cp.Minimize(obj), cons)
        assert prob.is_dcp(dpp=True)
        self._cvx = (prob, U, target, U_prev)

    def _cvxpy(self, U_j: np.ndarray, target: np.ndarray, solver: str) -> QPResult:
        if self._cvx is None:
            self._build_cvxpy()
        prob, U, tgt, U_prev = self._cvx
        tgt.value = target
        U_prev.value = U_j
        if solver == "OSQP":
            prob.solve(solver="OSQP", eps_abs=1e-10, eps_rel=1e-10, max_iter=200000,
                       polishing=True, warm_starting=True)
        else:
            prob.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12,
                       tol_feas=1e-12)
        if U.value is None:
            raise RuntimeError(f"Q-ILC QP failed: status {prob.status}")
        Uv = np.array(U.value)
        return QPResult(Uv, True, f"cvxpy-{solver}", -1, self.violation(Uv))


class LiftedQILC:
    """:class:`QILCUpdater` on every axis of a :class:`~gcs.learning.lifted.LiftedModel`.

    Axes are decoupled (block-diagonal F, per-axis bounds), so each axis is solved alone.
    Signals are ``(n_axes, N)`` arrays here.
    """

    def __init__(self, model, weights: QILCWeights = QILCWeights(),
                 bounds: AccelBounds | None = None, solver: Solver = "banded") -> None:
        self.model = model
        self.axes = []
        # warm-start active sets per axis (hints only; never change the optimum)
        self._warm: list[tuple[np.ndarray, np.ndarray] | None] = [None] * model.n_axes
        cache: dict[bytes, QILCUpdater] = {}
        for a in range(model.n_axes):
            key = model.markov[a].tobytes()
            if key not in cache:  # identical axes (G_x = G_y) share one factorisation
                cache[key] = QILCUpdater(model.F_axis(a), model.t_ilc, weights, bounds, solver)
            self.axes.append(cache[key])

    def solve(self, U_j: np.ndarray, target: np.ndarray) -> list[QPResult]:
        out = []
        for a, ax in enumerate(self.axes):
            res = ax.solve(U_j[a], target[a], self._warm[a])
            if res.active_set is not None:
                self._warm[a] = res.active_set
            out.append(res)
        return out

    def forget_warm_start(self) -> None:
        """Drop the remembered active sets (benchmarks: time a cold update)."""
        self._warm = [None] * len(self.axes)


@dataclass(frozen=True)
class ILCStep:
    """Result of one learning update (``U_{j+1}`` and what it was computed from).

    Arrays have the shape of the signals given to ``update``: (N,) or (N, n_axes).

    Attributes
    ----------
    U_next : next input U_{j+1} (the set-points of the next trial)
    D_hat : disturbance estimate \\hat D_j used in eq. (9.5)
    E_hat : predicted next error  F U_{j+1} - Y_d + \\hat D_j  (eq. 9.5)
    constrained : whether an acceleration bound was active on any axis
    solvers : how each axis was solved ("closed_form", "active_set", "cvxpy-...")
    """

    U_next: np.ndarray
    D_hat: np.ndarray
    E_hat: np.ndarray
    constrained: bool
    solvers: tuple[str, ...]

"""Interior point for the box-constrained Q-ILC problem of eq. (9.6)-(9.9), one axis.

    minimise  U^T M U / 2 - q^T U   subject to   lo <= G U <= hi

with ``G`` the scaled second difference (rows ``c = [1, -2, 1] / (|bound| t^2)``).
Mehrotra predictor-corrector on slacks ``s1 = hi - G U``, ``s2 = G U - lo`` with
multipliers ``z1, z2``; the Newton step solves ``(M + G^T (W1 + W2) G) dU = ...``: by dense
Cholesky with the banded ``G^T W G`` update (:class:`DenseOps`, the reference), or by any
:class:`Ops` (the O(N) banded KKT of :mod:`gcs.learning.banded`).
:class:`~gcs.learning.qilc.QILCUpdater` polishes the result on the active set it identifies.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class InteriorPoint:
    """Where the interior point stopped: input, slacks, multipliers, iterations."""

    U: np.ndarray
    s1: np.ndarray  # hi - G U
    s2: np.ndarray  # G U - lo
    z1: np.ndarray  # multipliers of the upper rows
    z2: np.ndarray  # multipliers of the lower rows
    iterations: int


def gtwg(stencil: np.ndarray, w: np.ndarray, N: int) -> np.ndarray:
    """``G^T diag(w) G`` for ``G`` made of the 3-point ``stencil`` (pentadiagonal, O(N))."""
    n = w.shape[0]
    H = np.zeros((N, N))
    k = np.arange(n)
    for a in range(3):
        for b in range(3):
            H[k + a, k + b] += stencil[a] * stencil[b] * w
    return H


class Ops(Protocol):
    """The operators the interior point needs: ``M U``, ``G U``, ``G^T v`` and a Newton
    factorisation ``factor(w) -> solve`` of ``M + G^T diag(w) G`` (LinAlgError if it fails)."""

    def M(self, U: np.ndarray) -> np.ndarray: ...
    def G(self, U: np.ndarray) -> np.ndarray: ...
    def GT(self, v: np.ndarray) -> np.ndarray: ...
    def newton(self, w: np.ndarray) -> Callable[[np.ndarray], np.ndarray]: ...


class DenseOps:
    """:class:`Ops` on dense ``M`` and ``G`` (Cholesky of ``M + gtwg``), O(N^3) a step."""

    def __init__(self, M: np.ndarray, G: np.ndarray) -> None:
        self._M, self._G, self._stencil = M, G, G[0, :3]

    def M(self, U: np.ndarray) -> np.ndarray:
        return self._M @ U

    def G(self, U: np.ndarray) -> np.ndarray:
        return self._G @ U

    def GT(self, v: np.ndarray) -> np.ndarray:
        return self._G.T @ v

    def newton(self, w: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        chol = sla.cho_factor(self._M + gtwg(self._stencil, w, self._M.shape[0]),
                              check_finite=False)
        return lambda r: sla.cho_solve(chol, r, check_finite=False)


def _max_step(x: np.ndarray, dx: np.ndarray) -> float:
    neg = dx < 0
    return min(1.0, float(np.min(-x[neg] / dx[neg]))) if neg.any() else 1.0


def interior_point(M: np.ndarray | None, G: np.ndarray | None, lo: float, hi: float,
                   U0: np.ndarray, q: np.ndarray, max_iter: int = 60,
                   ops: Ops | None = None) -> InteriorPoint | None:
    """Solve the box-constrained QP from the unconstrained optimum ``U0``.

    Parameters
    ----------
    M : (N, N) Hessian of eq. (9.6) / 2, positive definite.
    G : (N - 2, N) scaled second difference.
    lo, hi : scaled bounds.
    U0, q : unconstrained optimum and ``M U0 = q``.
    max_iter : iteration limit.
    ops : the operators (default :class:`DenseOps` of ``M`` and ``G``; then M, G may be None).

    Returns
    -------
    The last iterate (converged, or where the barrier Hessian stopped factoring), or None
    if ``max_iter`` iterations did not converge.
    """
    ops = DenseOps(M, G) if ops is None else ops
    U = U0.copy()
    g = ops.G(U)
    n = g.shape[0]
    s1 = np.maximum(hi - g, 1.0)
    s2 = np.maximum(g - lo, 1.0)
    z1 = np.ones(n)
    z2 = np.ones(n)
    qn = 1.0 + np.max(np.abs(q))
    for it in range(1, max_iter + 1):
        g = ops.G(U)
        r_d = ops.M(U) - q + ops.GT(z1 - z2)
        r_p1 = g + s1 - hi
        r_p2 = -g + s2 + lo
        mu = (s1 @ z1 + s2 @ z2) / (2 * n)
        if (np.max(np.abs(r_d)) <= 1e-9 * qn and max(np.max(np.abs(r_p1)),
                                                     np.max(np.abs(r_p2))) <= 1e-10
                and mu <= 1e-10):
            return InteriorPoint(U, s1, s2, z1, z2, it)
        W1, W2 = z1 / s1, z2 / s2
        try:
            newton = ops.newton(W1 + W2)
        except np.linalg.LinAlgError:  # barrier weights ~1e16: as far as IPM goes
            return InteriorPoint(U, s1, s2, z1, z2, it)

        def step(rc1, rc2, W1=W1, W2=W2, newton=newton, r_d=r_d, r_p1=r_p1, r_p2=r_p2,
                 s1=s1, s2=s2, z1=z1, z2=z2):
            t = W1 * r_p1 - rc1 / s1 - W2 * r_p2 + rc2 / s2
            dU = newton(-r_d - ops.GT(t))
            Gd = ops.G(dU)
            ds1 = -r_p1 - Gd
            ds2 = -r_p2 + Gd
            dz1 = -(rc1 + z1 * ds1) / s1
            dz2 = -(rc2 + z2 * ds2) / s2
            return dU, ds1, ds2, dz1, dz2

        aff = step(s1 * z1, s2 * z2)  # predictor (sigma = 0)
        a_aff = min(_max_step(s1, aff[1]), _max_step(s2, aff[2]), _max_step(z1, aff[3]),
                    _max_step(z2, aff[4]))
        mu_aff = ((s1 + a_aff * aff[1]) @ (z1 + a_aff * aff[3])
                  + (s2 + a_aff * aff[2]) @ (z2 + a_aff * aff[4])) / (2 * n)
        sigma = (mu_aff / mu) ** 3
        dU, ds1, ds2, dz1, dz2 = step(s1 * z1 + aff[1] * aff[3] - sigma * mu,
                                      s2 * z2 + aff[2] * aff[4] - sigma * mu)
        a = 0.995 * min(_max_step(s1, ds1), _max_step(s2, ds2), _max_step(z1, dz1),
                        _max_step(z2, dz2))
        U, s1, s2 = U + a * dU, s1 + a * ds1, s2 + a * ds2
        z1, z2 = z1 + a * dz1, z2 + a * dz2
    return None

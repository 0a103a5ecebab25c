"""The constrained Q-ILC update eq. (9.6)-(9.9) of one axis in O(N) per step.

The same method as the dense reference (:class:`~gcs.learning.qilc.QILCUpdater` with
``solver="active_set"``): closed form if no bound is violated, else a primal-dual active set
on the box-constrained QP, an interior point with a polish on its active set when that cycles,
every step a banded KKT solve of :class:`~gcs.learning.banded.BandedKKT` instead of a dense
Schur complement.  The optimum of eq. (9.6) is unique (M > 0), so both return the same
``U_{j+1}`` up to rounding (tested to 1e-8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .banded import BandedKKT, Rational
from .ipm import interior_point

__all__ = ["QPResult", "BandedQP"]



def active_set_update(up: np.ndarray, dn: np.ndarray, lam: np.ndarray, g: np.ndarray,
                      lo, hi, tol: float, changes: list[int]):
    """One primal-dual active-set update of the bound rows (dense and banded solvers).

    Active rows stay while their multiplier ``lam`` has the right sign, inactive rows enter
    when ``g`` violates a bound; both with tolerances so that degenerate rows (at the bound
    with lam ~ 0) do not flip-flop. Appends the number of changed rows to ``changes`` and
    returns ``(up, dn, state)``: ``"done"`` (no change), ``"cycling"`` (not contracting:
    PDAS may cycle off M-matrix problems) or ``"go"`` with the new sets.
    """
    eps = 1e-9 * max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1e-9
    new_up = np.where(up, lam >= -eps, ~dn & (g > hi + tol))
    new_dn = np.where(dn, lam <= eps, ~up & (g < lo - tol))
    changes.append(int(np.sum(new_up != up) + np.sum(new_dn != dn)))
    if changes[-1] == 0:
        return up, dn, "done"
    if len(changes) >= 3 and changes[-1] >= changes[-3]:
        return up, dn, "cycling"
    return new_up, new_dn, "go"

@dataclass(frozen=True)
class QPResult:
    """Solution of one axis: the input, whether a bound was active, and how it was solved."""

    U: np.ndarray
    active: bool
    solver: str
    iterations: int
    max_violation: float  # of the scaled constraints (relative to the bound)
    active_set: tuple[np.ndarray, np.ndarray] | None = None  # (upper, lower) rows at bound


class BandedQP:
    """Minimiser of eq. (9.6) s.t. ``lo <= G U <= hi`` for F realised by ``rat``.

    Parameters
    ----------
    rat : Rational
        Realisation of the axis' F (:func:`~gcs.learning.banded.rational_realisation`).
    N : int
    W_e, c : float
        Error weight and ``W_u + W_du``; ``W_du`` weights ``U - U_j``.
    W_du : float
    k, lo, hi : float or None
        Row scale ``1 / (|bound| t^2)`` and scaled bounds; ``k = None``: unconstrained.
    tol : float
        Feasibility tolerance on the scaled rows (relative to the bound).
    """

    def __init__(self, rat: Rational, N: int, W_e: float, c: float, W_du: float,
                 k: float | None, lo: float, hi: float, tol: float) -> None:
        self.rat, self.W_e, self.W_du = rat, W_e, W_du
        self.bounded = k is not None
        self.kkt = BandedKKT(rat, N, W_e, c, 1.0 if k is None else k)
        self.lo, self.hi, self.tol = lo, hi, tol
        self._free = self.kkt.factor()

    def rhs(self, U_j: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``q = F^T W_e (Y_d - D_hat) + W_du U_j``."""
        return self.W_e * self.rat.apply_T(target) + self.W_du * U_j

    def violation(self, U: np.ndarray) -> float:
        if not self.bounded:
            return 0.0
        g = self.kkt.G(U)
        return float(max(0.0, np.max(g - self.hi), np.max(self.lo - g)))

    def _equality(self, q: np.ndarray, up: np.ndarray, dn: np.ndarray):
        """Minimiser with the rows ``up`` at ``hi`` and ``dn`` at ``lo``: (U, lam)."""
        b = np.where(up, self.hi, self.lo)
        return self.kkt.factor(None, up, dn)(q, np.concatenate([b, [0.0, 0.0]]))

    def solve(self, U_j: np.ndarray, target: np.ndarray,
              warm: tuple[np.ndarray, np.ndarray] | None = None) -> QPResult:
        """As :meth:`gcs.learning.qilc.QILCUpdater.solve` (``warm``: a previous active set)."""
        q = self.rhs(U_j, target)
        U0 = self._free(q)[0]
        v0 = self.violation(U0)
        if not self.bounded or v0 <= self.tol:
            return QPResult(U0, False, "closed_form", 0, v0)
        res = self._active_set(U0, q, warm)
        if res is None:
            res = self._ipm(U0, q)
        if res is None:
            raise RuntimeError("banded Q-ILC QP: neither the active set nor the interior "
                               "point converged")
        return res

    def _active_set(self, U0: np.ndarray, q: np.ndarray, warm=None,
                    max_iter: int = 15) -> QPResult | None:
        """Primal-dual active set (semismooth Newton), one banded KKT solve per iteration."""
        g0 = self.kkt.G(U0)
        if warm is not None:
            up, dn = warm
        else:
            up, dn = g0 > self.hi, g0 < self.lo
        changes: list[int] = []
        n_iter = 0
        for n_iter in range(1, max_iter + 1):  # noqa: B007 (count reported)
            try:
                U, lam = self._equality(q, up, dn)
            except np.linalg.LinAlgError:
                return None
            g = self.kkt.G(U)
            up, dn, state = active_set_update(up, dn, lam, g, self.lo, self.hi, self.tol,
                                              changes)
            if state == "done":
                break
            if state == "cycling":
                return None
        else:
            return None
        viol = self.violation(U)
        eps = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
        if viol > self.tol or not (np.all(lam[up] >= -eps) and np.all(lam[dn] <= eps)):
            return None
        return QPResult(U, True, "banded_active_set", n_iter, viol, (up, dn))

    def _ipm(self, U0: np.ndarray, q: np.ndarray, max_iter: int = 60) -> QPResult | None:
        """Interior point on the banded Newton system, then a polish on its active set."""
        ip = interior_point(None, None, self.lo, self.hi, U0, q, max_iter, ops=self.kkt)
        if ip is None:
            return None
        it = ip.iterations
        up = (ip.z1 > ip.s1) | (ip.s1 < 1e-8)
        dn = ((ip.z2 > ip.s2) | (ip.s2 < 1e-8)) & ~up
        try:
            Up, lam = self._equality(q, up, dn)
            eps = 1e-7 * max(1.0, float(np.max(np.abs(lam))))
            ok = (self.violation(Up) <= self.tol and np.all(lam[up] >= -eps)
                  and np.all(lam[dn] <= eps))
        except np.linalg.LinAlgError:
            ok = False
        if ok:
            return QPResult(Up, True, "banded_ipm+polish", it, self.violation(Up), (up, dn))
        res = self._active_set(U0, q, (up, dn))
        if res is not None:
            return QPResult(res.U, True, "banded_ipm+active_set", it + res.iterations,
                            res.max_violation, res.active_set)
        return QPResult(ip.U, True, "banded_ipm", it, self.violation(ip.U), (up, dn))

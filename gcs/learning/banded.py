"""O(N) linear algebra of the Q-ILC problem eq. (9.6)-(9.9): a rational realisation of F and
one banded KKT system.

The lifted matrix F (eq. 8.14) is the lower-triangular Toeplitz matrix of the Markov
parameters ``h``; when ``h`` is the pulse response of a rational ``b(z^-1) / a(z^-1)`` of low
order ``r`` (eq. 9.12 with a whole-sample delay is r = 2 after the shift), ``F = T_a^-1 T_b``
with banded Toeplitz ``T_a``, ``T_b``, so ``Y = F U`` is the banded constraint
``T_a Y - T_b U = 0``.  With the output as a variable, every system the Q-ILC solvers need,

    (W_e F^T F + (W_u + W_du) I + G^T diag(w) G) U + G_A^T mu = q,   G_A U = b_A,

is a KKT system whose unknowns ``[u_k, y_k, nu_k, mu_k]`` interleaved per sample give a
band of width ~ 4 r + 3: LU (LAPACK ``gbtrf``) in O(N r^2) instead of O(N^3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as sig
from scipy.linalg import lapack

__all__ = ["Rational", "rational_realisation", "BandedKKT"]


@dataclass(frozen=True)
class Rational:
    """``h = impulse response of b / a`` (a[0] = 1), verified to ``error`` (relative)."""

    b: np.ndarray
    a: np.ndarray
    error: float

    @property
    def order(self) -> int:
        return len(self.a) - 1

    def apply(self, U: np.ndarray) -> np.ndarray:
        """``F U`` (zero initial state), O(N r)."""
        return sig.lfilter(self.b, self.a, U)

    def apply_T(self, V: np.ndarray) -> np.ndarray:
        """``F^T V`` (anti-causal filter), O(N r)."""
        return sig.lfilter(self.b, self.a, V[::-1])[::-1]


def rational_realisation(h: np.ndarray, max_order: int = 8,
                         rtol: float = 1e-11) -> Rational | None:
    """Lowest-order ``b / a`` whose pulse response reproduces ``h`` to ``rtol * max|h|``.

    Prony's method: ``a`` from the least-squares recursion ``sum_i a_i h[n - i] = 0`` for
    n > r, then ``b = (a * h)[:r + 1]``; the impulse response of ``b / a`` is checked against
    every sample of ``h``.  None if no order up to ``max_order`` passes (the caller keeps
    the dense solver).
    """
    h = np.asarray(h, dtype=float)
    N = h.shape[0]
    scale = float(np.max(np.abs(h)))
    if scale == 0 or N < 4:
        return None
    imp = np.zeros(N)
    imp[0] = 1.0
    for r in range(1, min(max_order, (N - 2) // 2) + 1):
        # rows n = r+1 .. N-1: h[n] = -sum_{i=1..r} a_i h[n-i]
        H = np.column_stack([h[r + 1 - i:N - i] for i in range(1, r + 1)])
        rhs = -h[r + 1:]
        a_tail, *_ = np.linalg.lstsq(H, rhs, rcond=None)
        a = np.concatenate([[1.0], a_tail])
        b = np.convolve(a, h)[:r + 1]
        with np.errstate(all="ignore"):
            hh = sig.lfilter(b, a, imp)
        err = float(np.max(np.abs(hh - h))) / scale
        if np.isfinite(err) and err <= rtol:
            return Rational(b, a, err)
    return None


class BandedKKT:
    """KKT systems of eq. (9.6) with the scaled stencil rows ``G`` of eq. (9.9), in O(N).

    Parameters
    ----------
    rat : Rational
        Realisation of F.
    N : int
        Samples.
    W_e, c : float
        Weight of the error and ``W_u + W_du`` (eq. 9.6).
    k : float
        Scale of the constraint rows: ``G = k * [1, -2, 1]`` (``1 / (|bound| t^2)``).
    """

    def __init__(self, rat: Rational, N: int, W_e: float, c: float, k: float) -> None:
        self.rat, self.N, self.W_e, self.c, self.k = rat, N, W_e, c, k
        self.stencil = k * np.array([1.0, -2.0, 1.0])
        r = max(rat.order, 2)
        self.kl = self.ku = 4 * r + 2  # band half-widths of the interleaved unknowns
        n = 4 * N
        rows, cols, vals = [], [], []

        def put(i, j, v):
            rows.append(i)
            cols.append(j)
            vals.append(v)

        idx = np.arange(N)
        a, b = rat.a, rat.b
        put(4 * idx, 4 * idx, np.full(N, c))  # u_k: c
        put(4 * idx + 1, 4 * idx + 1, np.full(N, W_e))  # y_k: W_e
        for d in range(len(a)):  # dynamics row i: sum_d a_d y_{i-d} - b_d u_{i-d} = 0
            i = idx[d:]
            put(4 * i + 2, 4 * (i - d) + 1, np.full(i.size, a[d]))
            put(4 * (i - d) + 1, 4 * i + 2, np.full(i.size, a[d]))
        for d in range(len(b)):
            i = idx[d:]
            put(4 * i + 2, 4 * (i - d), np.full(i.size, -b[d]))
            put(4 * (i - d), 4 * i + 2, np.full(i.size, -b[d]))
        self._rows = np.concatenate(rows)
        self._cols = np.concatenate(cols)
        self._base = self._band(self._rows, self._cols, np.concatenate(vals), n)
        self.n = n

    def _band(self, rows, cols, vals, n) -> np.ndarray:
        kl, ku = self.kl, self.ku
        ab = np.zeros((2 * kl + ku + 1, n))
        np.add.at(ab, (kl + ku + rows - cols, cols), vals)
        return ab

    # ------------------------------------------------------------ operators
    def G(self, U: np.ndarray) -> np.ndarray:
        """Scaled second difference ``G U`` (N - 2 rows)."""
        s = self.stencil
        return s[0] * U[:-2] + s[1] * U[1:-1] + s[2] * U[2:]

    def GT(self, v: np.ndarray) -> np.ndarray:
        """``G^T v``."""
        s, out = self.stencil, np.zeros(self.N)
        out[:-2] += s[0] * v
        out[1:-1] += s[1] * v
        out[2:] += s[2] * v
        return out

    def M(self, U: np.ndarray) -> np.ndarray:
        """``(W_e F^T F + c I) U`` through the realisation."""
        return self.W_e * self.rat.apply_T(self.rat.apply(U)) + self.c * U

    # ------------------------------------------------------------ factor / solve
    def factor(self, w: np.ndarray | None = None, up: np.ndarray | None = None,
               dn: np.ndarray | None = None):
        """Factor the KKT matrix with ``G^T diag(w) G`` added (IPM) and/or the rows
        ``up | dn`` as equalities (active set).  Returns a solver ``(q, b_A) -> (U, mu)``.

        Raises ``numpy.linalg.LinAlgError`` if the matrix is singular.
        """
        N, n, s = self.N, self.n, self.stencil
        ab = self._base.copy()
        d0 = self.kl + self.ku  # band row of the diagonal: A[i, j] -> ab[d0 + i - j, j]
        m = N - 2
        if w is not None:  # G^T W G, pentadiagonal in u: A[4(i+p), 4(i+q)] += s_p s_q w_i
            for p in range(3):
                for q in range(3):
                    ab[d0 + 4 * (p - q), 4 * q:4 * (m + q):4] += s[p] * s[q] * w
        A = np.zeros(N, dtype=bool)
        if up is not None:
            A[:m] = up | dn
        ia = np.flatnonzero(A)
        for p in range(3):  # active rows: G_k u = b_k (row 4k+3) and G_k^T mu_k (column)
            ab[d0 + 3 - 4 * p, 4 * (ia + p)] = s[p]
            ab[d0 - 3 + 4 * p, 4 * ia + 3] = s[p]
        ab[d0, 4 * np.flatnonzero(~A) + 3] = 1.0  # inactive: mu_k = 0
        lu, piv, info = lapack.dgbtrf(ab, self.kl, self.ku, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded KKT singular (dgbtrf info = {info})")

        def solve(q: np.ndarray, b_A: np.ndarray | None = None):
            rhs = np.zeros(n)
            rhs[0::4] = q
            if b_A is not None:
                rhs[4 * ia + 3] = b_A[ia]
            x, inf = lapack.dgbtrs(lu, self.kl, self.ku, rhs, piv, overwrite_b=1)
            if inf != 0:
                raise np.linalg.LinAlgError(f"dgbtrs info = {inf}")
            return x[0::4], x[3::4][:m]

        return solve

    def newton(self, w: np.ndarray):
        """:class:`~gcs.learning.ipm.Ops` Newton step: ``(M + G^T diag(w) G)^-1``.

        Raises ``LinAlgError`` once the condition bound ``max(w) |stencil|^2 / c`` of that
        SPD matrix passes ``1 / eps`` (LU of the KKT matrix would still succeed, but the step
        has no correct digit left: where the dense Cholesky of the reference stops).
        """
        if float(np.max(w)) * float(self.stencil @ self.stencil) > self.c / np.finfo(float).eps:
            raise np.linalg.LinAlgError("barrier Hessian beyond double precision")
        solve = self.factor(w)
        return lambda r: solve(r)[0]

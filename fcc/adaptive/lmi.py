"""Minimum actuator (closed-loop attitude) bandwidth of Assumption 2 / Remark 4 (thesis §2.3).

For the hedging MRAC of eqs. (2.16)-(2.22) with projection bounds
:math:`|[\\hat W_x]_{ij}| \\le \\bar w_{ij}`, Gruenwald et al. prove boundedness and
:math:`e \\to 0` if one :math:`\\mathcal P = \\mathcal P^T > 0` satisfies

.. math::

    \\mathcal A^T \\mathcal P + \\mathcal P \\mathcal A < 0, \\qquad
    \\mathcal A = \\begin{bmatrix} A_r + B\\bar W_x^T & BM \\\\ -\\bar W_x^T & -M
    \\end{bmatrix} \\qquad (2.23)-(2.24)

at all :math:`2^{mn}` corners :math:`\\bar W_x` of the projection box. The box is centred
on the origin (§2.4: "the convex set delimited by the projection operator centred on the
origin"), see ``docs/reproduction.md``. For fixed :math:`M` the condition is an LMI
feasibility problem in :math:`\\mathcal P`; it holds for large :math:`M` (Remark 4), so the
minimum :math:`M` is found by bisection.

Usage::

    python -m fcc.adaptive.lmi            # both bound sets of the thesis (§2.4, §2.5)
    python -m fcc.adaptive.lmi --wn 4 --zeta 0.7 --bounds 1.7 0.65

References
----------
Thesis §2.3, Assumption 2, Remark 4, eqs. (2.23)-(2.24); §2.4 (5.5 rad/s), §2.5 (2.9 rad/s).
B. C. Gruenwald, D. Wagner, T. Yucelen, J. A. Muse, "Computing actuator bandwidth limits
for model reference adaptive control", Int. J. Control 89(12), 2016 (thesis ref. [51]).
"""

from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "THESIS_M_MIN",
    "LmiResult",
    "box_corners",
    "corner_matrix",
    "lmi_feasible",
    "minimum_bandwidth",
    "axis_model",
]

G = 9.81

#: (omega_n, zeta, bounds, thesis M_min) of §2.4 and §2.5.
THESIS_M_MIN = {
    "2.4": (4.0, 0.7, (1.8, 0.65), 5.5),
    "2.5": (2.3, 0.7, (0.55, 0.35), 2.9),
}


def axis_model(omega_n: float, zeta: float, g: float = G) -> tuple[NDArray, NDArray]:
    """Reference matrix :math:`A_r` and input :math:`B` of one horizontal axis (eq. 2.14).

    State ``[p, v]`` of the x axis, input the pitch; :math:`B = [0, -g]^T` (the sign does
    not change the LMI for a box centred on the origin).
    """
    A_r = np.array([[0.0, 1.0], [-omega_n**2, -2.0 * zeta * omega_n]])
    B = np.array([[0.0], [-g]])
    return A_r, B


def box_corners(bounds: ArrayLike) -> list[NDArray[np.float64]]:
    """All :math:`2^{mn}` corners of the box :math:`|[\\bar W]_{ij}| \\le` ``bounds[i, j]``."""
    b = np.asarray(bounds, dtype=float)
    if b.ndim == 1:
        b = b[:, None]
    flat = b.ravel()
    out = []
    for signs in itertools.product((-1.0, 1.0), repeat=flat.size):
        out.append((np.array(signs) * flat).reshape(b.shape))
    return out


def corner_matrix(A_r: NDArray, B: NDArray, W_bar: NDArray, M: NDArray) -> NDArray:
    """:math:`\\mathcal A` of eq. (2.23) for one corner ``W_bar`` (n, m) and bandwidths M."""
    Mm = np.atleast_2d(np.diag(np.atleast_1d(M)) if np.ndim(M) <= 1 else M)
    return np.block([[A_r + B @ W_bar.T, B @ Mm], [-W_bar.T, -Mm]])


def lmi_feasible(
    matrices: list[NDArray], margin: float = 1e-6, solver: str = "CLARABEL"
) -> bool:
    """Is there one :math:`\\mathcal P > 0` with :math:`\\mathcal A_i^T\\mathcal P +
    \\mathcal P\\mathcal A_i < 0` for every ``A_i`` (eq. 2.24)?

    Homogeneous in :math:`\\mathcal P`, so it is normalised by :math:`\\mathcal P \\succeq I`
    and the strict inequality replaced by :math:`\\preceq -\\text{margin}\\,\\mathcal P`
    (a tiny decay rate; the bisection limit is insensitive to it below ~1e-4).
    """
    N = matrices[0].shape[0]
    P = cp.Variable((N, N), symmetric=True)
    eye = np.eye(N)
    cons = [P >> eye]
    for A in matrices:
        L = A.T @ P + P @ A + 2.0 * margin * P
        cons.append(0.5 * (L + L.T) << 0)
    prob = cp.Problem(cp.Minimize(cp.trace(P) * 0.0), cons)
    try:
        prob.solve(solver=solver)
    except cp.SolverError:
        prob.solve(solver="SCS")
    if prob.status not in ("optimal", "optimal_inaccurate"):
        return False
    # check the LMI independently of the solver's tolerances
    Pv = 0.5 * (P.value + P.value.T)
    if np.linalg.eigvalsh(Pv).min() <= 0:
        return False
    return all(np.linalg.eigvalsh(A.T @ Pv + Pv @ A).max() < 0 for A in matrices)


@dataclass(frozen=True)
class LmiResult:
    """Minimum bandwidth and the bracket the bisection ended with [rad/s]."""

    M_min: float
    M_low: float
    M_high: float
    n_corners: int


def minimum_bandwidth(
    omega_n: float,
    zeta: float,
    bounds: ArrayLike,
    M_low: float = 0.1,
    M_high: float = 100.0,
    tol: float = 1e-3,
    g: float = G,
) -> LmiResult:
    """Smallest :math:`M` for which eq. (2.24) holds at all corners of eq. (2.23) (Remark 4).

    One axis (n = 2, m = 1, four corners); the two horizontal axes of §2.4 share the bounds
    and decouple, so the value holds for :math:`M_\\phi` and :math:`M_\\theta` alike.

    Parameters
    ----------
    omega_n, zeta : float
        Reference model of the axis [rad/s], [-].
    bounds : array_like, shape (2,)
        Projection bounds :math:`\\bar w` on :math:`[\\hat W_x]_{1,1}, [\\hat W_x]_{2,1}`.
    M_low, M_high : float
        Initial bracket [rad/s]; ``M_high`` must be feasible.
    tol : float
        Relative width of the final bracket.
    """
    A_r, B = axis_model(omega_n, zeta, g)
    corners = box_corners(np.asarray(bounds, dtype=float).reshape(-1, 1))

    def feasible(M: float) -> bool:
        return lmi_feasible([corner_matrix(A_r, B, W, np.array([M])) for W in corners])

    if not feasible(M_high):
        raise ValueError(f"minimum_bandwidth: M_high = {M_high} is not feasible; raise it")
    if feasible(M_low):
        return LmiResult(M_low, M_low, M_low, len(corners))
    lo, hi = M_low, M_high
    while hi - lo > tol * hi:
        mid = np.sqrt(lo * hi) if hi / lo > 4 else 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return LmiResult(hi, lo, hi, len(corners))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fcc.adaptive.lmi",
        description="Minimum closed-loop attitude bandwidth M_min of Remark 4 (eqs. 2.23-2.24)"
        " by bisection on an LMI feasibility problem (cvxpy). Without options: the §2.4 and"
        " §2.5 bound sets next to the thesis values.",
    )
    ap.add_argument("--wn", type=float, help="reference natural frequency [rad/s]")
    ap.add_argument("--zeta", type=float, default=0.7, help="reference damping [-]")
    ap.add_argument("--bounds", type=float, nargs=2, metavar=("W11", "W21"),
                    help="projection bounds on [W_x]_11, [W_x]_21")
    args = ap.parse_args(argv)
    if args.wn is not None or args.bounds is not None:
        if args.wn is None or args.bounds is None:
            ap.error("--wn and --bounds go together")
        r = minimum_bandwidth(args.wn, args.zeta, args.bounds)
        print(f"M_min = {r.M_min:.3f} rad/s  ({r.n_corners} corners, bracket "
              f"[{r.M_low:.3f}, {r.M_high:.3f}])")
        return 0
    print(f"{'case':<6}{'omega_n':>9}{'zeta':>6}{'bounds':>14}{'M_min':>9}{'thesis':>8}"
          f"{'error':>8}")
    for case, (wn, zeta, bounds, thesis) in THESIS_M_MIN.items():
        r = minimum_bandwidth(wn, zeta, bounds)
        print(f"§{case:<5}{wn:>9.2f}{zeta:>6.2f}{str(bounds):>14}{r.M_min:>9.3f}"
              f"{thesis:>8.2f}{100 * (r.M_min / thesis - 1):>7.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())

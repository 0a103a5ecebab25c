"""Robustness terms for adaptive laws with time-varying parameters (thesis Ch. 3-4).

* :func:`sigma_modification` -- leakage law, eq. (3.46).
* :func:`tanh_robust_term` and :func:`tanh_bound_lhs` with the constants
  :data:`X_STAR`, :data:`ALPHA_STAR` -- the smooth replacement of ``sign`` and the bound
  of eq. (3.27), used by eqs. (3.25), (3.55) and (4.35).
* :func:`abs_elementwise` and :func:`plus` -- the element-wise absolute value of §4.4.2
  (Lemma 1: ``|AB| <= |A||B|``) and the smooth "plus" majorant of Lemma 2, eq. (4.33).

References
----------
Thesis §3.4.1-3.4.2, §4.4.2. M. M. Polycarpou, P. A. Ioannou, "A robust adaptive nonlinear
control design", Automatica 32(3), 1996 (the tanh bound, thesis ref. [103]).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

__all__ = [
    "ALPHA_STAR",
    "X_STAR",
    "abs_elementwise",
    "plus",
    "sigma_modification",
    "tanh_bound_lhs",
    "tanh_robust_term",
]

# x* solves exp(-2x) + 1 - 2x = 0 (stationary point of x (1 - tanh x)), eq. (3.27).
X_STAR: float = float(brentq(lambda x: np.exp(-2.0 * x) + 1.0 - 2.0 * x, 0.1, 2.0))
# alpha* = x* (1 - tanh x*) = 0.2785 < 1/e = 0.3679, eq. (3.27).
ALPHA_STAR: float = float(X_STAR * (1.0 - np.tanh(X_STAR)))


def sigma_modification(
    theta_hat: ArrayLike, Phi: ArrayLike, gamma: float | ArrayLike, sigma: float
) -> NDArray[np.float64]:
    """sigma-modified update law, eq. (3.46).

    .. math:: \\dot{\\hat\\theta} = \\Gamma\\Phi - \\sigma\\hat\\theta

    (eq. 3.46 with :math:`\\Phi = e x^2`). ``gamma`` is a scalar or a (q, q) matrix,
    ``sigma > 0`` the leakage rate [1/s].
    """
    if not sigma >= 0.0:
        raise ValueError(f"sigma_modification: sigma = {sigma!r}, must be >= 0")
    th = np.atleast_1d(np.asarray(theta_hat, dtype=float))
    ph = np.atleast_1d(np.asarray(Phi, dtype=float))
    G = np.asarray(gamma, dtype=float)
    Gphi = G * ph if G.ndim == 0 else G @ ph
    return Gphi - sigma * th


def tanh_robust_term(e: ArrayLike, lam: float) -> NDArray[np.float64]:
    """Element-wise :math:`\\tanh(\\lambda e)`, the smooth ``sign(e)`` of eqs. (3.25), (4.35).

    ``lam`` is :math:`\\lambda > 0` [1/unit of e]; large ``lam`` approaches ``sign``.
    """
    if not lam > 0.0:
        raise ValueError(f"tanh_robust_term: lam = {lam!r}, must be > 0")
    return np.tanh(lam * np.asarray(e, dtype=float))


def tanh_bound_lhs(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """Left side of eq. (3.27): :math:`|x|\\,(1 - \\tanh|x/y|)`.

    Eq. (3.27): :math:`0 \\le |x|(1 - \\tanh|x/y|) \\le \\alpha^* |y|` for all real x and
    non-zero y, with :math:`\\alpha^* =` :data:`ALPHA_STAR` :math:`< 1/e_{log}`. With
    :math:`x = e`, :math:`y = 1/\\lambda` this is the step from eq. (3.26) to (3.28).
    """
    xa = np.abs(np.asarray(x, dtype=float))
    ya = np.abs(np.asarray(y, dtype=float))
    if np.any(ya == 0.0):
        raise ValueError("tanh_bound_lhs: y must be non-zero (eq. 3.27)")
    return xa * (1.0 - np.tanh(xa / ya))


def abs_elementwise(A: ArrayLike) -> NDArray[np.float64]:
    """Element-wise absolute value :math:`|A|` of a vector or matrix (§4.4.2, Definition).

    Lemma 1: :math:`|AB| \\le |A||B|` element-wise.
    """
    return np.abs(np.asarray(A, dtype=float))


def plus(A: ArrayLike) -> NDArray[np.float64]:
    """The "plus" majorant of Lemma 2, eq. (4.33): :math:`A^+_{ij} = (A_{ij}^2 + 1)/2`.

    Smooth in A and :math:`|A| \\le A^+` element-wise (from :math:`(|a| - 1)^2 \\ge 0`);
    used on :math:`S(\\omega_d)`, :math:`\\omega_d`, :math:`\\dot\\omega_d` in eq. (4.35).
    """
    a = np.asarray(A, dtype=float)
    return 0.5 * (a * a + 1.0)

"""Projection operators for adaptive update laws.

Two operators, one file, because the Ch. 2 MRAC of the FCC and the Ch. 3-4 studies both
need a bounded parameter estimate:

* :func:`smooth_projection` -- the norm-ball projection of thesis eq. (3.37), cases C1-C3:
  keeps ``||theta_hat||**2 <= eps1 + delta1`` (set :math:`\\Omega_{\\hat\\theta}`, eq. 3.36).
* :func:`rectangular_projection` -- the element-wise ("box", Lavretsky & Wise) projection
  used by eq. (2.21): keeps every entry ``lower_ij <= [W_hat]_ij <= upper_ij``.

Both are continuous (locally Lipschitz) vector fields, so an ODE solver integrating
``theta_hat_dot = Proj(theta_hat, Phi)`` keeps the estimate in its set up to the solver's
tolerance; neither clips the state.

References
----------
Thesis §3.4.2, eqs. (3.35)-(3.45); §2.3, eq. (2.21).
E. Lavretsky, K. A. Wise, *Robust and Adaptive Control*, Springer 2013, Ch. 11
(projection operator, Lemma 11.3).
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ProjectionCase", "projection_case", "rectangular_projection", "smooth_projection"]


class ProjectionCase(Enum):
    """Which branch of eq. (3.37) is active."""

    C1 = "C1"  # ||theta_hat||^2 < eps1: inside Omega_l, unmodified law
    C2 = "C2"  # on/outside the inner ball, Phi points inward: unmodified law
    C3 = "C3"  # on/outside the inner ball, Phi points outward: scaled-down radial part


def _check_ball(eps1: float, delta1: float) -> None:
    if not eps1 > 0.0:
        raise ValueError(f"smooth_projection: eps1 = {eps1!r}, must be > 0 (eq. 3.35)")
    if not delta1 > 0.0:
        raise ValueError(f"smooth_projection: delta1 = {delta1!r}, must be > 0 (eq. 3.36)")


def projection_case(theta_hat: ArrayLike, Phi: ArrayLike, eps1: float) -> ProjectionCase:
    """Return the case C1, C2 or C3 of eq. (3.37) for ``(theta_hat, Phi)``.

    Parameters
    ----------
    theta_hat : array_like, shape (q,) or scalar
        Current estimate :math:`\\hat\\theta`.
    Phi : array_like, same shape as ``theta_hat``
        Unprojected update direction :math:`\\Phi` (e.g. :math:`e x^2`, eq. 3.37).
    eps1 : float
        Squared radius of :math:`\\Omega_{\\ell_\\theta}` (eq. 3.35).
    """
    th = np.atleast_1d(np.asarray(theta_hat, dtype=float))
    ph = np.atleast_1d(np.asarray(Phi, dtype=float))
    if float(th @ th) < eps1:
        return ProjectionCase.C1
    if float(ph @ th) <= 0.0:
        return ProjectionCase.C2
    return ProjectionCase.C3


def smooth_projection(
    theta_hat: ArrayLike,
    Phi: ArrayLike,
    eps1: float,
    delta1: float,
    gamma: float | ArrayLike = 1.0,
) -> NDArray[np.float64]:
    """Smooth norm-ball projection operator, eq. (3.37).

    .. math::

        \\mathrm{Proj}(\\hat\\theta, \\Phi) =
        \\begin{cases}
            \\Gamma\\Phi & \\|\\hat\\theta\\|^2 < \\varepsilon_1 \\;(C1) \\text{ or }
                \\Phi^T\\hat\\theta \\le 0 \\;(C2) \\\\
            \\Gamma\\Phi - f\\,
                \\dfrac{\\hat\\theta^T\\Gamma\\Phi}{\\hat\\theta^T\\Gamma\\hat\\theta}
                \\Gamma\\hat\\theta,
            \\; f = \\dfrac{\\|\\hat\\theta\\|^2 - \\varepsilon_1}{\\delta_1}
                & \\text{otherwise } (C3)
        \\end{cases}

    For a scalar gain :math:`\\Gamma = \\gamma_\\theta I` this is exactly eq. (3.37):
    :math:`\\gamma_\\theta(\\Phi - (\\|\\hat\\theta\\|^2-\\varepsilon_1)\\Phi^T\\hat\\theta\\,
    \\hat\\theta / (\\delta_1\\|\\hat\\theta\\|^2))`. For a matrix gain it is the
    :math:`\\Gamma`-weighted form (Lavretsky & Wise, eq. 11.37) that keeps the invariance
    (3.38): in C3, :math:`\\tfrac{d}{dt}\\|\\hat\\theta\\|^2 =
    2\\hat\\theta^T\\Gamma\\Phi\\,(\\varepsilon_1 + \\delta_1 - \\|\\hat\\theta\\|^2)/\\delta_1`
    (eq. 3.40), zero on the boundary of :math:`\\Omega_{\\hat\\theta}` and negative outside.

    Parameters
    ----------
    theta_hat : array_like, shape (q,) or scalar
        Current estimate :math:`\\hat\\theta`.
    Phi : array_like, same shape
        Unprojected update direction :math:`\\Phi`.
    eps1 : float
        :math:`\\varepsilon_1 > 0`, squared radius where projection starts (eq. 3.35).
    delta1 : float
        :math:`\\delta_1 > 0`, width of the transition layer: the estimate stays in
        :math:`\\|\\hat\\theta\\|^2 \\le \\varepsilon_1 + \\delta_1` (eq. 3.36).
    gamma : float or array_like, shape (q, q)
        Adaptation gain :math:`\\gamma_\\theta > 0` or symmetric positive-definite
        :math:`\\Gamma_\\theta`.

    Returns
    -------
    ndarray, shape of ``theta_hat`` (at least 1-D)
        :math:`\\dot{\\hat\\theta}`, a new array.
    """
    _check_ball(eps1, delta1)
    th = np.atleast_1d(np.asarray(theta_hat, dtype=float))
    ph = np.atleast_1d(np.asarray(Phi, dtype=float))
    if th.shape != ph.shape or th.ndim != 1:
        raise ValueError(
            f"smooth_projection: theta_hat shape {th.shape} and Phi shape {ph.shape} "
            "must be equal and 1-D"
        )
    G = np.asarray(gamma, dtype=float)
    Gphi = G * ph if G.ndim == 0 else G @ ph
    norm2 = float(th @ th)
    if norm2 < eps1 or float(ph @ th) <= 0.0:  # C1, C2
        return Gphi
    Gth = G * th if G.ndim == 0 else G @ th
    f = (norm2 - eps1) / delta1  # eq. (3.37), C3
    return Gphi - f * float(th @ Gphi) / float(th @ Gth) * Gth


def rectangular_projection(
    W_hat: ArrayLike,
    Y: ArrayLike,
    bound: ArrayLike | None = None,
    *,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    eps: float = 0.1,
) -> NDArray[np.float64]:
    """Element-wise (rectangular / box) projection operator, as used by eq. (2.21).

    Each entry is projected independently with the scalar Lavretsky-Wise operator on the
    interval :math:`[c - h, c + h]` (centre :math:`c`, half-width :math:`h`):

    .. math::

        f(w) = \\frac{(1+\\epsilon)(w - c)^2 - h^2}{\\epsilon h^2}, \\qquad
        \\mathrm{Proj}(w, y) =
        \\begin{cases}
            y\\,(1 - f(w)) & f(w) > 0 \\text{ and } y\\,(w - c) > 0 \\\\
            y & \\text{otherwise}
        \\end{cases}

    :math:`f = 0` at :math:`|w-c| = h/\\sqrt{1+\\epsilon}` and :math:`f = 1` on the
    box face, where the outward rate vanishes; beyond the face it points inward. So
    :math:`\\dot W = \\gamma\\,\\mathrm{Proj}(W, Y)` started in the box never leaves it
    (e.g. :math:`|[\\hat W_x]_{ij}| \\le` bound of §2.4).

    Parameters
    ----------
    W_hat : array_like, any shape
        Current estimate :math:`\\hat W`.
    Y : array_like, same shape
        Unprojected update direction (e.g. :math:`x e^T P B`, eq. 2.21).
    bound : array_like, broadcastable to ``W_hat``, optional
        Symmetric box :math:`|[\\hat W]_{ij}| \\le` ``bound``; ``np.inf`` disables an entry.
    lower, upper : array_like, optional
        General box instead of ``bound`` (both required, ``lower < upper``).
    eps : float
        Transition-layer tolerance :math:`\\epsilon \\in (0, 1]`.

    Returns
    -------
    ndarray, shape of ``W_hat``
        :math:`\\mathrm{Proj}(\\hat W, Y)` (multiply by :math:`\\gamma` as in eq. 2.21).
    """
    w = np.asarray(W_hat, dtype=float)
    y = np.asarray(Y, dtype=float)
    if w.shape != y.shape:
        raise ValueError(
            f"rectangular_projection: W_hat shape {w.shape} and Y shape {y.shape} must match"
        )
    if not 0.0 < eps <= 1.0:
        raise ValueError(f"rectangular_projection: eps = {eps!r}, must be in (0, 1]")
    if bound is not None:
        if lower is not None or upper is not None:
            raise ValueError("rectangular_projection: give either bound or lower/upper")
        h = np.broadcast_to(np.asarray(bound, dtype=float), w.shape)
        c = np.zeros_like(w)
    else:
        if lower is None or upper is None:
            raise ValueError("rectangular_projection: bound or both lower and upper required")
        lo = np.broadcast_to(np.asarray(lower, dtype=float), w.shape)
        hi = np.broadcast_to(np.asarray(upper, dtype=float), w.shape)
        if np.any(~(hi > lo)):
            raise ValueError("rectangular_projection: every upper must be > lower")
        h = 0.5 * (hi - lo)
        c = 0.5 * (hi + lo)
    if np.any(~(h > 0.0)):
        raise ValueError("rectangular_projection: every bound must be > 0")
    d = w - c
    finite = np.isfinite(h)
    h_safe = np.where(finite, h, 1.0)
    f = np.where(finite, ((1.0 + eps) * d**2 - h_safe**2) / (eps * h_safe**2), -np.inf)
    active = (f > 0.0) & (y * d > 0.0)
    return np.where(active, y * (1.0 - f), y)

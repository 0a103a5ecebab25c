"""RTS fixed-interval smoother of a scalar random-walk disturbance, thesis §9.2.2 (Algorithm 3).

Model (per axis, time domain, samples k = 1..N of one trial j)::

    d(k+1) = d(k) + w(k),                 w ~ N(0, Q)          eq. (9.3)
    y(k)   = F(q) u_j(k) + d(k) + mu(k),  mu ~ N(0, R)         eq. (9.4)

The known input enters the *measurement*, so the smoother runs on the residual
``r(k) = y(k) - F(q) u_j(k)`` (filterpy's ``rts_smoother`` would treat a ``B u`` term in the
state equation instead, see docs/learning.md).  The state is scalar and the gains do not depend on
the data, so the smoother is a fixed linear map ``d_hat = S r + s0 d0``;
:func:`smoother_operator` precomputes it for fast repeated use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["RTSResult", "rts_random_walk", "random_walk_covariances", "smoother_operator"]

Form = Literal["textbook", "printed"]


@dataclass(frozen=True)
class RTSResult:
    """Output of :func:`rts_random_walk`; arrays are (N,) or (N, m) like the residual.

    Attributes
    ----------
    d_hat : smoothed estimate  \\hat d(k)
    d_prior : forward prior  \\hat d_f^-(k)
    d_post : forward posterior  \\hat d_f^+(k)
    P_prior, P_post, P_smooth : (N,) variances P_f^-(k), P_f^+(k), P(k)
    K : (N,) forward Kalman gains K(k)
    """

    d_hat: np.ndarray
    d_prior: np.ndarray
    d_post: np.ndarray
    P_prior: np.ndarray
    P_post: np.ndarray
    P_smooth: np.ndarray
    K: np.ndarray


def random_walk_covariances(N: int, P0: float, Q: float, R: float,
                            first_prior: Literal["P0", "P0+Q"] = "P0"):
    """Forward and smoothed variances of the scalar random walk (data independent).

    Returns ``(P_prior, P_post, K, H, P_smooth)``, each of shape (N,); ``H[k]`` is the smoother
    gain for k < N-1 (``H[N-1] = 0``).
    """
    if N < 1:
        raise ValueError(f"N = {N}, must be >= 1")
    for name, v in (("P0", P0), ("Q", Q), ("R", R)):
        if not v >= 0:
            raise ValueError(f"{name} = {v}, must be >= 0")
    if R == 0 and P0 == 0:
        raise ValueError("P0 and R cannot both be zero")
    P_prior = np.empty(N)
    P_post = np.empty(N)
    K = np.empty(N)
    P_prior[0] = P0 if first_prior == "P0" else P0 + Q
    for k in range(N):
        K[k] = P_prior[k] / (P_prior[k] + R)  # K(k) = P_f^-(k) [P_f^-(k) + R]^-1
        P_post[k] = (1.0 - K[k]) * P_prior[k]  # P_f^+(k) = [I - K(k)] P_f^-(k)
        if k + 1 < N:
            P_prior[k + 1] = P_post[k] + Q  # P_f^-(k+1) = P_f^+(k) + Q
    H = np.zeros(N)
    H[:-1] = P_post[:-1] / P_prior[1:]  # smoother gain  P_f^+(k) (P_f^-(k+1))^-1
    P_smooth = P_post.copy()
    for k in range(N - 2, -1, -1):  # P(k) = P_f^+(k) - H(k) [P_f^-(k+1) - P(k+1)] H(k)
        P_smooth[k] = P_post[k] - H[k] ** 2 * (P_prior[k + 1] - P_smooth[k + 1])
    return P_prior, P_post, K, H, P_smooth


def rts_random_walk(r: np.ndarray, P0: float, Q: float, R: float, d0: float | np.ndarray = 0.0,
                    *, form: Form = "textbook",
                    first_prior: Literal["P0", "P0+Q"] = "P0") -> RTSResult:
    """Smooth the residual ``r = y - F u_j`` with the random-walk model eq. (9.3)-(9.4).

    Parameters
    ----------
    r : ndarray, shape (N,) or (N, m)
        Residual samples r(1..N); columns are smoothed independently (same gains).
    P0, Q, R : float
        Prior variance, random-walk and measurement variances (Table 9.1: 0.1, 0.1, 0.01).
    d0 : float or (m,)
        Prior mean \\hat d_f0 of the first sample.
    form : {"textbook", "printed"}
        ``"textbook"``: RTS recursion (Rauch-Tung-Striebel; Algorithm 2 specialised).
        ``"printed"``: Algorithm 3 as printed, whose smoother uses the forward *prior*
        \\hat d_f(k) (the posterior of k-1) in place of the posterior, i.e. a one-sample lag
        and y(N) unused.
    first_prior : {"P0", "P0+Q"}
        Whether P0 is the prior variance of d(1) or of d(0) (then propagated once).
    """
    if form not in ("textbook", "printed"):
        raise ValueError(f"form = {form!r}, must be 'textbook' or 'printed'")
    r = np.asarray(r, dtype=float)
    N = r.shape[0]
    P_prior, P_post, K, H, P_smooth = random_walk_covariances(N, P0, Q, R, first_prior)
    d_prior = np.empty_like(r)
    d_post = np.empty_like(r)
    a = np.broadcast_to(np.asarray(d0, dtype=float), r.shape[1:]).astype(float)
    for k in range(N):
        d_prior[k] = a
        # eq. Algorithm 3: d_f^+(k) = d_f^-(k) + K(k) [y(k) - d_f^-(k) - F(q) u_j(k)]
        d_post[k] = a + K[k] * (r[k] - a)
        a = d_post[k]  # random walk: d_f^-(k+1) = d_f^+(k)
    base = d_post if form == "textbook" else d_prior
    d_hat = np.empty_like(r)
    d_hat[N - 1] = base[N - 1]  # smoother initialisation  \hat d(N) = \hat d_f(N)
    for k in range(N - 2, -1, -1):
        # \hat d(k) = \hat d_f(k) + H(k) [\hat d(k+1) - \hat d_f^-(k+1)]
        d_hat[k] = base[k] + H[k] * (d_hat[k + 1] - d_prior[k + 1])
    return RTSResult(d_hat, d_prior, d_post, P_prior, P_post, P_smooth, K)


def smoother_operator(N: int, P0: float, Q: float, R: float, *, form: Form = "textbook",
                      first_prior: Literal["P0", "P0+Q"] = "P0") -> tuple[np.ndarray, np.ndarray]:
    """The smoother as a linear map: ``d_hat = S @ r + s0 * d0``.

    Returns ``S`` of shape (N, N) and ``s0`` of shape (N,), obtained by running
    :func:`rts_random_walk` on the unit vectors (exact up to rounding).
    """
    S = rts_random_walk(np.eye(N), P0, Q, R, 0.0, form=form, first_prior=first_prior).d_hat
    s0 = rts_random_walk(np.zeros(N), P0, Q, R, 1.0, form=form, first_prior=first_prior).d_hat
    return S, s0

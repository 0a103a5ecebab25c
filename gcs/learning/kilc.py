"""Kalman-filter ILC (K-ILC) baseline: Schoellig, Mueller, D'Andrea (2012), thesis ref. [252].

An iteration-domain Kalman filter on the whole lifted disturbance vector::

    D_{j+1} = D_j + omega_j,            omega ~ N(0, Q I_N)
    Y_j     = F U_j + D_j + mu_j,       mu    ~ N(0, R I_N)

one measurement update per trial (full N x N covariance), followed by the same Q-ILC update
eq. (9.5)-(9.9) as S-ILC.  Table 9.1: P(0) = 0.1 I, R = 0.01 I, Q = 0.1 I.

With P(0), Q and R all multiples of I_N (and the identity measurement matrix) the covariance
stays a multiple of I_N; ``covariance="auto"`` then propagates that scalar (identical
numbers, O(N) instead of O(N^3)); ``"full"`` always carries the N x N matrix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla

from .lifted import LiftedModel, as_axes, from_axes
from .qilc import AccelBounds, ILCStep, LiftedQILC, QILCWeights, Solver

__all__ = ["KILCParams", "KalmanILC", "kalman_update"]


@dataclass(frozen=True)
class KILCParams:
    """K-ILC parameters as multiples of I_N; defaults are Table 9.1 ("K-ILC")."""

    P0: float = 0.1
    R: float = 0.01
    Q: float = 0.1
    weights: QILCWeights = QILCWeights()


def kalman_update(D_prior: np.ndarray, P_prior: np.ndarray | float, r: np.ndarray,
                  R: np.ndarray | float) -> tuple[np.ndarray, np.ndarray | float, np.ndarray]:
    """Measurement update with ``r = Y_j - F U_j = D_j + mu_j`` (identity measurement matrix).

    Returns ``(D_post, P_post, K)``; covariances are (N, N) or scalars (times I_N).
    """
    if np.ndim(P_prior) == 0 and np.ndim(R) == 0:
        K = P_prior / (P_prior + R)  # K = P^- (P^- + R)^-1
        return D_prior + K * (r - D_prior), (1.0 - K) ** 2 * P_prior + K**2 * R, K
    N = r.shape[0]
    P = np.asarray(P_prior, dtype=float) * (np.eye(N) if np.ndim(P_prior) == 0 else 1.0)
    Rm = np.asarray(R, dtype=float) * (np.eye(N) if np.ndim(R) == 0 else 1.0)
    K = sla.solve(P + Rm, P, assume_a="pos").T  # K = P^- (P^- + R)^-1  (both symmetric)
    D_post = D_prior + K @ (r - D_prior)  # D^+ = D^- + K (Y - F U - D^-)
    IK = np.eye(N) - K
    P_post = IK @ P @ IK.T + K @ Rm @ K.T  # Joseph form: stays symmetric PSD
    return D_post, P_post, K


class KalmanILC:
    """K-ILC for a lifted model; holds the filter state (D_hat, P) as its only state.

    Parameters
    ----------
    model : LiftedModel
    params : KILCParams
    bounds : AccelBounds or None
    solver : {"banded", "active_set", "cvxpy", "osqp"}
    covariance : {"auto", "full"}
        ``"full"`` carries N x N covariances per axis (Schoellig et al.); ``"auto"`` uses the
        exact scalar form when every covariance is a multiple of I_N.
    """

    def __init__(self, model: LiftedModel, params: KILCParams = KILCParams(),
                 bounds: AccelBounds | None = None, solver: Solver = "banded",
                 covariance: Literal["auto", "full"] = "auto") -> None:
        if covariance not in ("auto", "full"):
            raise ValueError(f"covariance = {covariance!r}, must be 'auto' or 'full'")
        self.model = model
        self.params = params
        self.covariance = covariance
        self.qilc = LiftedQILC(model, params.weights, bounds, solver)
        self.reset()

    def reset(self) -> None:
        """Back to the prior: D_hat = 0, P = P(0) (prior of the first trial's disturbance)."""
        m = self.model
        self.D_hat = np.zeros((m.n_axes, m.n_samples))
        if self.covariance == "full":
            self.P = [self.params.P0 * np.eye(m.n_samples) for _ in range(m.n_axes)]
        else:
            self.P = [float(self.params.P0) for _ in range(m.n_axes)]

    def update(self, U_j: np.ndarray, Y_j: np.ndarray, Y_d: np.ndarray) -> ILCStep:
        """Filter update with trial j, Q-ILC update, then time update ``P += Q``."""
        m, p = self.model, self.params
        U = as_axes(U_j, m.n_axes, m.n_samples, "U_j")
        Y = as_axes(Y_j, m.n_axes, m.n_samples, "Y_j")
        Yd = as_axes(Y_d, m.n_axes, m.n_samples, "Y_d")
        D_post = np.empty_like(self.D_hat)
        for a, ax in enumerate(self.qilc.axes):
            r = Y[a] - ax.F @ U[a]
            R = p.R if np.ndim(self.P[a]) == 0 else p.R * np.eye(m.n_samples)
            D_post[a], P_post, _ = kalman_update(self.D_hat[a], self.P[a], r, R)
            # time update D_{j+1} = D_j + omega:  P^-_{j+1} = P^+_j + Q
            self.P[a] = P_post + (p.Q if np.ndim(P_post) == 0 else p.Q * np.eye(m.n_samples))
        self.D_hat = D_post
        res = self.qilc.solve(U, Yd - D_post)
        U_next = np.stack([r.U for r in res])
        E_hat = np.stack([ax.F @ U_next[a] for a, ax in enumerate(self.qilc.axes)]) - Yd + D_post
        nd = np.ndim(Y_j)
        return ILCStep(from_axes(U_next, nd), from_axes(D_post, nd), from_axes(E_hat, nd),
                       any(r.active for r in res), tuple(r.solver for r in res))

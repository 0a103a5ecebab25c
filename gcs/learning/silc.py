"""Smoother-based ILC (S-ILC), thesis §9.2 (Algorithm 3 + eq. 9.5-9.9).

Each trial j: residual ``r = Y_j - F U_j`` -> RTS smoother of the random-walk disturbance
(eq. 9.3-9.4) -> ``D_hat_j`` -> Q-ILC update (eq. 9.6, optional eq. 9.7) -> ``U_{j+1}``.
The estimate uses trial j only (no memory across iterations), as in Algorithm 3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .lifted import LiftedModel, as_axes, from_axes
from .qilc import AccelBounds, ILCStep, LiftedQILC, QILCWeights, Solver
from .smoother import rts_random_walk

__all__ = ["SILCParams", "SmootherILC"]


@dataclass(frozen=True)
class SILCParams:
    """S-ILC parameters; defaults are Table 9.1 ("Proposed").

    Attributes
    ----------
    P0, R, Q : float
        Smoother prior variance, measurement and random-walk variances (0.1, 0.01, 0.1).
    weights : QILCWeights
        W_e = I, W_du = 0.01 I, W_u = 0.
    d0 : {"zero", "first_residual"}
        Prior mean \\hat d_f0 of the smoother (open in the thesis; default 0).
    form : {"textbook", "printed"}
        RTS recursion, or Algorithm 3 as printed (one-sample-lagged prior).
    first_prior : {"P0", "P0+Q"}
        P(0) is the prior variance of the first sample, or of the sample before it.
    """

    P0: float = 0.1
    R: float = 0.01
    Q: float = 0.1
    weights: QILCWeights = QILCWeights()
    d0: Literal["zero", "first_residual"] = "zero"
    form: Literal["textbook", "printed"] = "textbook"
    first_prior: Literal["P0", "P0+Q"] = "P0"


class SmootherILC:
    """S-ILC for a lifted model of one or more decoupled axes.

    Stateless between trials: ``update(U_j, Y_j, Y_d)`` depends only on its arguments.

    Parameters
    ----------
    model : LiftedModel
        Nominal (identified) lifted model; ``Y`` and ``Y_d`` are sampled at
        ``model.output_times()``.
    params : SILCParams
    bounds : AccelBounds or None
        Input-acceleration bounds eq. (9.7), the same for every axis.
    solver : {"banded", "active_set", "cvxpy", "osqp"}
        Used only when a bound is active.

    Examples
    --------
    >>> ilc = SmootherILC(model)            # doctest: +SKIP
    >>> step = ilc.update(U_j, Y_j, Y_d)    # doctest: +SKIP
    >>> U_next, D_hat = step.U_next, step.D_hat  # doctest: +SKIP
    """

    def __init__(self, model: LiftedModel, params: SILCParams = SILCParams(),
                 bounds: AccelBounds | None = None, solver: Solver = "banded") -> None:
        self.model = model
        self.params = params
        if params.d0 not in ("zero", "first_residual"):
            raise ValueError(f"SILCParams.d0 = {params.d0!r}, must be 'zero' or 'first_residual'")
        self.qilc = LiftedQILC(model, params.weights, bounds, solver)

    def estimate(self, U_j: np.ndarray, Y_j: np.ndarray) -> np.ndarray:
        """Smoothed disturbance \\hat D_j from one trial (Algorithm 3), shape like ``Y_j``."""
        m = self.model
        U = as_axes(U_j, m.n_axes, m.n_samples, "U_j")
        Y = as_axes(Y_j, m.n_axes, m.n_samples, "Y_j")
        return from_axes(self._estimate(U, Y), np.ndim(Y_j))

    def _estimate(self, U: np.ndarray, Y: np.ndarray) -> np.ndarray:
        r = Y - np.stack([ax.F @ U[a] for a, ax in enumerate(self.qilc.axes)])  # y - F(q) u_j
        p = self.params
        d0 = r[:, 0] if p.d0 == "first_residual" else np.zeros(r.shape[0])
        # the RTS recursion on every axis at once: O(N), the same numbers as the linear map
        # smoother_operator() builds (O(N^2) to build and apply) to rounding
        return rts_random_walk(r.T, p.P0, p.Q, p.R, d0, form=p.form,
                               first_prior=p.first_prior).d_hat.T

    def update(self, U_j: np.ndarray, Y_j: np.ndarray, Y_d: np.ndarray) -> ILCStep:
        """One S-ILC iteration: smoother, eq. (9.5), Q-ILC eq. (9.6)-(9.9).

        Parameters
        ----------
        U_j : (N,) or (N, n_axes)
            Input applied in trial j, samples u(0..N-1).
        Y_j : like U_j
            Measured output y(m..m+N-1) of trial j.
        Y_d : like U_j
            Desired output at the same samples.
        """
        m = self.model
        U = as_axes(U_j, m.n_axes, m.n_samples, "U_j")
        Y = as_axes(Y_j, m.n_axes, m.n_samples, "Y_j")
        Yd = as_axes(Y_d, m.n_axes, m.n_samples, "Y_d")
        D_hat = self._estimate(U, Y)
        res = self.qilc.solve(U, Yd - D_hat)
        U_next = np.stack([r.U for r in res])
        E_hat = np.stack([ax.F @ U_next[a] for a, ax in enumerate(self.qilc.axes)]) - Yd + D_hat
        nd = np.ndim(Y_j)
        return ILCStep(from_axes(U_next, nd), from_axes(D_hat, nd), from_axes(E_hat, nd),
                       any(r.active for r in res), tuple(r.solver for r in res))

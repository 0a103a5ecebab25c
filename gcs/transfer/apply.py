"""Transfer of a learnt set-point table, u_2 = M u_1^L (thesis §10.2.3, Algorithm 4).

The table ``U = [u(0), ..., u(N-1)]`` is sampled at t_ILC (the lifted-model input times of
:mod:`gcs.learning.lifted`).  :func:`transfer_setpoints` runs the continuous map M(s) from zero
initial state on a continuous-time reading of the table and samples its output at the same
instants k t_ILC:

* ``"foh"`` (default): the table is the samples of a signal linear between samples
  (first-order/triangle hold).  Non-causal by half a sample in continuous time, which is fine
  offline (the whole table is known on the GCS).  The source saw the staircase of u_1^L and the
  target sees the staircase of u_2, so both carry the same half-sample hold lag: the transfer
  of the underlying smooth signal is what matches.
* ``"zoh"``: the table is a staircase; the sampled output of M is held again on the target,
  which adds a second half-sample lag (docs/reproduction.md: loses reduction at coarse t_ILC).
* ``"tustin"``: bilinear discretisation (scipy), zero initial state of the discrete filter.

``foh`` and ``zoh`` are exact for the stated reading (matrix exponential of the augmented
state), with the continuous state of M equal to zero at t = 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from gcs.learning import error_norm

from .synthesis import map_tf

__all__ = ["Discretisation", "discretise_map", "transfer_setpoints", "learn", "LearningRun"]

Discretisation = Literal["foh", "zoh", "tustin"]


def discretise_map(M, t_ilc: float, method: Discretisation = "foh"):
    """Discrete matrices of ``M`` for the chosen table reading.

    Returns ``(Phi, G0, G1, C, D)`` with ``x_{k+1} = Phi x_k + G0 u_k + G1 u_{k+1}`` and
    ``u_2[k] = C x_k + D u_k`` (``G1 = 0`` for ``"zoh"``), or for ``"tustin"`` the pair
    ``(b, a)`` of a discrete transfer function.
    """
    if not t_ilc > 0:
        raise ValueError(f"t_ilc = {t_ilc}, must be > 0")
    Mt = map_tf(M)
    if method == "tustin":
        n, d = (np.asarray(c, dtype=float).ravel() for c in control.tfdata(Mt))
        b, a, _ = sig.cont2discrete((n, d), t_ilc, method="bilinear")
        return np.ravel(b), np.ravel(a)
    if method not in ("foh", "zoh"):
        raise ValueError(f"method = {method!r}, must be 'foh', 'zoh' or 'tustin'")
    ss = control.tf2ss(Mt)
    A, B, C, D = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (ss.A, ss.B, ss.C, ss.D))
    nx = A.shape[0]
    # x' = A x + B u, u(t) = u_k + (u_{k+1} - u_k) (t - kT) / T  (foh) or u_k (zoh):
    # expm([[A, B, 0], [0, 0, I], [0, 0, 0]] T) = [[Phi, Gam1, Gam2], ...]
    Maug = np.zeros((nx + 2, nx + 2))
    Maug[:nx, :nx] = A * t_ilc
    Maug[:nx, nx:nx + 1] = B * t_ilc
    Maug[nx, nx + 1] = 1.0
    E = sla.expm(Maug)
    Phi, Gam1, Gam2 = E[:nx, :nx], E[:nx, nx:nx + 1], E[:nx, nx + 1:]
    if method == "zoh":
        return Phi, Gam1, np.zeros_like(Gam1), C, D
    return Phi, Gam1 - Gam2, Gam2, C, D  # u_k Gam1 + (u_{k+1} - u_k) Gam2


def _filter_axis(mats, u: np.ndarray, method: str) -> np.ndarray:
    if method == "tustin":
        b, a = mats
        return sig.lfilter(b, a, u)  # zero initial state of the discrete filter
    Phi, G0, G1, C, D = mats
    u_next = np.append(u[1:], u[-1])  # after the table: held (only x_N, unused, needs it)
    x = np.zeros(Phi.shape[0])  # zero initial state of M at t = 0
    out = np.empty_like(u)
    for k in range(u.size):
        out[k] = C[0] @ x + D[0, 0] * u[k]
        x = Phi @ x + G0[:, 0] * u[k] + G1[:, 0] * u_next[k]
    return out


def transfer_setpoints(M, U1_L: np.ndarray, t_ilc: float,
                       method: Discretisation = "foh") -> np.ndarray:
    """u_2 = M u_1^L (Algorithm 4, "transferred setpoint"), zero initial state.

    Parameters
    ----------
    M : TransferMap, control.TransferFunction or (num, den)
        Continuous transfer map.
    U1_L : ndarray, shape (N,) or (N, n_axes)
        Learnt set-point table of the source, samples u(0..N-1) at ``t_ilc``.
    t_ilc : float
        Sampling time of the table [s].
    method : {"foh", "zoh", "tustin"}
        Continuous reading of the table (module doc).

    Returns
    -------
    ndarray, shape of ``U1_L``
        The target's first set-point table U_{1,T}.
    """
    U = np.asarray(U1_L, dtype=float)
    if U.ndim not in (1, 2) or U.shape[0] < 1 or not np.all(np.isfinite(U)):
        raise ValueError(f"U1_L has shape {U.shape} or non-finite values; need (N,) or "
                         "(N, n_axes), finite")
    mats = discretise_map(M, t_ilc, method)
    if U.ndim == 1:
        return _filter_axis(mats, U, method)
    return np.column_stack([_filter_axis(mats, U[:, a], method) for a in range(U.shape[1])])


@dataclass(frozen=True)
class LearningRun:
    """Trials of one learning phase: applied U_j, measured Y_j, ||E_j||_2, and the next U."""

    U: tuple[np.ndarray, ...]
    Y: tuple[np.ndarray, ...]
    norms: np.ndarray
    U_next: np.ndarray | None


def learn(ilc, trial: Callable[[int, np.ndarray], np.ndarray], U_first: np.ndarray,
          Y_d: np.ndarray, n_trials: int, final_update: bool) -> LearningRun:
    """Apply ``U_first``, then ``n_trials - 1`` S-ILC updates and trials (plus one if asked).

    ``trial(j, U_j) -> Y_j`` is the shell (a simulation or a flight); ``ilc`` anything with
    ``update(U_j, Y_j, Y_d).U_next`` (:class:`gcs.learning.SmootherILC`).
    """
    if n_trials < 1:
        raise ValueError(f"n_trials = {n_trials}, must be >= 1")
    U = np.array(U_first, dtype=float)
    Us, Ys, norms = [], [], []
    U_next = None
    for j in range(n_trials):
        Y = np.asarray(trial(j, U), dtype=float)
        Us.append(U)
        Ys.append(Y)
        norms.append(error_norm(Y_d, Y))
        if j < n_trials - 1 or final_update:
            U_next = ilc.update(U, Y, Y_d).U_next
            U = U_next
    return LearningRun(tuple(Us), tuple(Ys), np.array(norms), U_next if final_update else None)

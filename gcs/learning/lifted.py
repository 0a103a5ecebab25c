"""Lifted (time-domain, iteration-domain MIMO) representation of a repeated trial, thesis §8.4.3.

A trial applies the input samples ``u(0), ..., u(N-1)`` (zero-order hold, period ``t_ilc``)
and records the output.  With a plant of relative degree ``m`` (one sample for the
zero-order hold plus the dead time in whole samples), the first output sample that the
input can move is ``y(m)``; the lifted output is therefore shifted by ``m`` samples so that
the diagonal of the Toeplitz matrix is not zero (eq. 8.13-8.14, "shifted by one time step to
accommodate the plant delay", generalised here from m = 1 to any m)::

    Y_j = [y(m), ..., y(m+N-1)]^T = F U_j + D,   U_j = [u(0), ..., u(N-1)]^T,

    F[i, k] = h[i - k]  (i >= k),  h[n] = f_{m+n}  (Markov parameters, eq. 8.10).

Several decoupled axes (x and y of the eight-shape) form a block-diagonal model; signals are
then arrays of shape ``(N, n_axes)`` (time down the rows), and ``(N,)`` for one axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

__all__ = [
    "LiftedModel",
    "lift_continuous",
    "lift_discrete",
    "pulse_response_continuous",
    "pulse_response_discrete",
    "as_axes",
    "from_axes",
]


def as_axes(X: np.ndarray, n_axes: int, n_samples: int, name: str = "signal") -> np.ndarray:
    """Return ``X`` as a float array of shape ``(n_axes, N)`` (one row per axis).

    Accepts ``(N,)`` when ``n_axes == 1`` and ``(N, n_axes)`` otherwise.
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1 and n_axes == 1 and X.shape[0] == n_samples:
        return X[None, :].copy()
    if X.ndim == 2 and X.shape == (n_samples, n_axes):
        return X.T.copy()
    expected = f"({n_samples},)" if n_axes == 1 else f"({n_samples}, {n_axes})"
    raise ValueError(f"{name} has shape {X.shape}; expected {expected}")


def from_axes(X: np.ndarray, like_ndim: int) -> np.ndarray:
    """Inverse of :func:`as_axes`: ``(n_axes, N)`` back to ``(N,)`` or ``(N, n_axes)``."""
    return X[0].copy() if like_ndim == 1 else X.T.copy()


def _as_ss(sys) -> control.StateSpace:
    if isinstance(sys, tuple) and len(sys) == 2:
        sys = control.tf(*sys)
    if isinstance(sys, control.TransferFunction):
        sys = control.tf2ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"model must be a control TF/SS or (num, den); got {type(sys).__name__}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"model must be SISO per axis; got {sys.noutputs}x{sys.ninputs}")
    return sys


def pulse_response_continuous(sys, t_ilc: float, n: int, delay: float = 0.0) -> np.ndarray:
    """Sampled response ``h[k] = y(k t_ilc)``, k = 0..n-1, to a unit pulse held on [0, t_ilc).

    Exact for a continuous LTI model with any (also fractional) dead time ``delay``: with the
    step response s(t) of the delay-free model, ``h[k] = s(k T - tau) - s((k-1) T - tau)``,
    evaluated with the matrix exponential (zero-order-hold sampling).

    Parameters
    ----------
    sys : control.TransferFunction | control.StateSpace | (num, den)
        Continuous SISO model (eq. 9.10, 9.12 without the delay).
    t_ilc : float
        Sampling time [s].
    n : int
        Number of samples.
    delay : float
        Dead time tau >= 0 [s] (eq. 9.12: 0.25 s).
    """
    if t_ilc <= 0:
        raise ValueError(f"t_ilc = {t_ilc}, must be > 0")
    if delay < 0:
        raise ValueError(f"delay = {delay}, must be >= 0")
    ss = _as_ss(sys)
    if ss.isdtime(strict=True):
        raise ValueError("pulse_response_continuous needs a continuous-time model")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    nx = A.shape[0]

    def gamma(t: float) -> tuple[np.ndarray, np.ndarray]:
        # [[A, B], [0, 0]] t  ->  expm = [[Phi(t), Gamma(t)], [0, 1]]
        Maug = np.zeros((nx + 1, nx + 1))
        Maug[:nx, :nx] = A * t
        Maug[:nx, nx:] = B * t
        E = sla.expm(Maug)
        return E[:nx, :nx], E[:nx, nx:]

    Phi_T, Gam_T = gamma(t_ilc)
    # step response s(t) at t_k = k T - tau for k = 0..n-1 (zero for t_k < 0)
    ratio = delay / t_ilc
    k0 = math.ceil(ratio - 1e-9)  # first k with t_k >= 0
    eps0 = max(k0 * t_ilc - delay, 0.0)
    s = np.zeros(n + 1)  # s[k+1] = s(t_k); s[0] = s(t_{-1}) = 0
    if k0 < n:
        x = gamma(eps0)[1] if eps0 > 0 else np.zeros((nx, 1))
        for k in range(k0, n):
            s[k + 1] = (C @ x).item() + D.item()
            x = Phi_T @ x + Gam_T
    return np.diff(s)  # h[k] = s(t_k) - s(t_{k-1})


def pulse_response_discrete(A, B, C, D, n: int, delay_steps: int = 0) -> np.ndarray:
    """``h[k]``, k = 0..n-1, of ``x+ = A x + B u(k - d), y = C x + D u(k - d)`` to a unit pulse.

    ``h[d] = D``, ``h[d + i] = C A^(i-1) B`` for i >= 1 (Markov parameters, eq. 8.10-8.12).
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    if delay_steps < 0:
        raise ValueError(f"delay_steps = {delay_steps}, must be >= 0")
    h = np.zeros(n)
    if delay_steps < n:
        h[delay_steps] = D.item()
    x = B.copy()
    for k in range(delay_steps + 1, n):
        h[k] = (C @ x).item()  # f_k = C A^(k-1) B, eq. (8.12)
        x = A @ x
    return h


@dataclass(frozen=True)
class LiftedModel:
    """Lifted model ``Y = F U + D`` of ``n_axes`` decoupled SISO axes (eq. 8.13-8.14).

    Attributes
    ----------
    markov : ndarray, shape (n_axes, N)
        ``markov[a, n]`` is the output of axis ``a`` at sample ``shift + n`` caused by a unit
        input pulse at sample 0 (Markov parameter ``f_{shift+n}``).
    t_ilc : float
        Sampling time of the ILC signals [s].
    shift : int
        Relative degree m (samples) between ``U`` and ``Y``: ``Y`` holds ``y(m..m+N-1)``.
    delay_steps : int
        Whole samples of dead time contained in ``shift`` (reporting only).
    """

    markov: np.ndarray
    t_ilc: float
    shift: int
    delay_steps: int = 0

    def __post_init__(self) -> None:
        h = np.array(self.markov, dtype=float, ndmin=2)
        if h.ndim != 2:
            raise ValueError(f"markov must be (n_axes, N); got shape {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("markov parameters must be finite")
        if self.t_ilc <= 0:
            raise ValueError(f"t_ilc = {self.t_ilc}, must be > 0")
        if self.shift < 0:
            raise ValueError(f"shift = {self.shift}, must be >= 0")
        if np.any(h[:, 0] == 0.0):
            raise ValueError("the first Markov parameter (diagonal of F) is zero: wrong shift")
        h.setflags(write=False)
        object.__setattr__(self, "markov", h)

    @property
    def n_axes(self) -> int:
        return self.markov.shape[0]

    @property
    def n_samples(self) -> int:
        return self.markov.shape[1]

    def F_axis(self, axis: int = 0) -> np.ndarray:
        """Lower-triangular Toeplitz matrix F of one axis, shape (N, N), eq. (8.14)."""
        h = self.markov[axis]
        return sla.toeplitz(h, np.zeros_like(h))

    @property
    def F(self) -> np.ndarray:
        """Block-diagonal lifted matrix of all axes, shape (n_axes N, n_axes N)."""
        return sla.block_diag(*(self.F_axis(a) for a in range(self.n_axes)))

    def apply(self, U: np.ndarray) -> np.ndarray:
        """``F U`` per axis; ``U`` of shape (N,) or (N, n_axes), result the same shape."""
        Ua = as_axes(U, self.n_axes, self.n_samples, "U")
        Y = np.stack([self.F_axis(a) @ Ua[a] for a in range(self.n_axes)])
        return from_axes(Y, np.ndim(U))

    def input_times(self, t0: float = 0.0) -> np.ndarray:
        """Times of ``u(0..N-1)`` [s]."""
        return t0 + self.t_ilc * np.arange(self.n_samples)

    def output_times(self, t0: float = 0.0) -> np.ndarray:
        """Times of ``y(m..m+N-1)`` [s] (where ``Y_d`` must be sampled)."""
        return t0 + self.t_ilc * (self.shift + np.arange(self.n_samples))

    def with_axes(self, n_axes: int) -> LiftedModel:
        """The same SISO model repeated on ``n_axes`` axes (``G_x = G_y``, §9.4.3)."""
        if self.n_axes != 1:
            raise ValueError(f"with_axes needs a one-axis model; this one has {self.n_axes}")
        return LiftedModel(np.repeat(self.markov, n_axes, axis=0), self.t_ilc, self.shift,
                           self.delay_steps)


def _shift_of(h: np.ndarray, rtol: float) -> int:
    scale = np.max(np.abs(h))
    if scale == 0:
        raise ValueError("pulse response is identically zero")
    return int(np.argmax(np.abs(h) > rtol * scale))


def lift_continuous(sys, t_ilc: float, n_samples: int, *, delay: float = 0.0, n_axes: int = 1,
                    shift: int | None = None, rtol: float = 1e-9) -> LiftedModel:
    """Lift a continuous SISO model with dead time, sampled with zero-order hold at ``t_ilc``.

    ``shift`` (relative degree m in samples) defaults to the first sample whose pulse response
    exceeds ``rtol`` times its peak; e.g. eq. (9.12) at 0.05 s gives m = 5 + 1 = 6.
    """
    n_probe = n_samples + math.ceil(delay / t_ilc) + 4
    h = pulse_response_continuous(sys, t_ilc, n_probe, delay)
    m = _shift_of(h, rtol) if shift is None else shift
    if m + n_samples > n_probe:
        h = pulse_response_continuous(sys, t_ilc, m + n_samples, delay)
    markov = np.tile(h[m:m + n_samples], (n_axes, 1))
    return LiftedModel(markov, float(t_ilc), int(m), int(math.floor(delay / t_ilc + 1e-9)))


def lift_discrete(A, B, C, D, t_ilc: float, n_samples: int, *, delay_steps: int = 0,
                  n_axes: int = 1, shift: int | None = None, rtol: float = 1e-9) -> LiftedModel:
    """Lift a discrete SISO state-space model (e.g. an identified one) with input delay."""
    n_probe = n_samples + delay_steps + 4
    h = pulse_response_discrete(A, B, C, D, n_probe, delay_steps)
    m = _shift_of(h, rtol) if shift is None else shift
    if m + n_samples > n_probe:
        h = pulse_response_discrete(A, B, C, D, m + n_samples, delay_steps)
    markov = np.tile(h[m:m + n_samples], (n_axes, 1))
    return LiftedModel(markov, float(t_ilc), int(m), int(delay_steps))

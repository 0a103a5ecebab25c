"""Identification of the closed loop (set-point -> position) from input/output data, §9.4.3.

The thesis identifies the complementary sensitivity with PBSID; here a subspace method
(PO-MOESP, Verhaegen & Verdult 2007, in this module, or ``nfoursid``'s implementation of the
same method) gives A and C, and then, for each
candidate input delay d, B, the initial state and an output offset are a linear least-squares
problem with D = 0 (strictly proper after the delay).  The delay with the smallest simulation
error wins (with D = 0, a model with one sample too much delay cannot fit, so the search is
not ambiguous).  The set-point sequence is planned before the trial, so within a trial it does
not depend on the output noise and the open-loop consistency conditions of subspace methods
hold for the map x_sp -> x_m.

Returns an :class:`IdentifiedModel` (discrete state space + delay), which lifts to F and
converts to a continuous transfer function for reports (zero-order-hold inverse, or Tustin as
in the thesis' footnote to eq. 9.12).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg as sla

from .lifted import LiftedModel, lift_discrete

__all__ = ["IdentifiedModel", "identify", "d2c"]


def d2c(A, B, C, D, dt: float, method: Literal["zoh", "tustin"] = "zoh"):
    """Continuous (Ac, Bc, Cc, Dc) of a discrete model.

    ``"zoh"``: exact inverse of zero-order-hold sampling, ``logm([[A, B], [0, I]]) / dt``.
    ``"tustin"``: inverse bilinear map, ``Ac = 2/dt (A + I)^-1 (A - I)``,
    ``Bc = 2/dt (A + I)^-1 B``, ``Cc = 2 C (A + I)^-1``, ``Dc = D - C (A + I)^-1 B``.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    n, m = B.shape
    if method == "zoh":
        Maug = np.block([[A, B], [np.zeros((m, n)), np.eye(m)]])
        L = np.real(sla.logm(Maug)) / dt
        return L[:n, :n], L[:n, n:], C, D
    if method == "tustin":
        Ainv = np.linalg.inv(A + np.eye(n))
        return (2.0 / dt) * Ainv @ (A - np.eye(n)), (2.0 / dt) * Ainv @ B, 2.0 * C @ Ainv, \
            D - C @ Ainv @ B
    raise ValueError(f"method = {method!r}, must be 'zoh' or 'tustin'")


@dataclass(frozen=True)
class IdentifiedModel:
    """Discrete model ``x+ = A x + B u(k - d), y = C x`` identified from data.

    Attributes
    ----------
    A, B, C, D : ndarray
        Discrete state space (D = 0 by construction).
    dt : float
        Sampling time [s].
    delay_steps : int
        Input delay d [samples]; the dead time is ``d * dt``.
    fit : float
        Simulation fit on the data, ``100 (1 - ||y - y_sim|| / ||y - mean(y)||)`` [%].
    singular_values : ndarray
        Subspace singular values (for order selection).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    delay_steps: int
    fit: float
    singular_values: np.ndarray
    delay_errors: dict[int, float] | None = None  # simulation error per candidate delay

    @property
    def delay(self) -> float:
        """Dead time [s]."""
        return self.delay_steps * self.dt

    def continuous_tf(self, method: Literal["zoh", "tustin"] = "zoh") -> control.TransferFunction:
        """Continuous transfer function without the delay (multiply by e^{-delay s})."""
        return control.ss2tf(control.ss(*d2c(self.A, self.B, self.C, self.D, self.dt, method)))

    def poles(self, method: Literal["zoh", "tustin"] = "zoh") -> np.ndarray:
        """Continuous-time poles [rad/s]."""
        return np.linalg.eigvals(d2c(self.A, self.B, self.C, self.D, self.dt, method)[0])

    def lifted(self, n_samples: int, n_axes: int = 1) -> LiftedModel:
        """Lifted model at ``dt`` (use the same model on every axis, G_x = G_y)."""
        return lift_discrete(self.A, self.B, self.C, self.D, self.dt, n_samples,
                             delay_steps=self.delay_steps, n_axes=n_axes)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Response from rest to ``u`` (deviation variables)."""
        h = lift_discrete(self.A, self.B, self.C, self.D, self.dt, len(u),
                          delay_steps=self.delay_steps, shift=0).markov[0]
        return np.convolve(u, h)[: len(u)]

    def report(self, method: Literal["zoh", "tustin"] = "zoh") -> str:
        """E.g. ``e^{-0.250 s} (0.0800 s + 1.940) / (s^2 + 1.752 s + 2.010)``."""
        tf = self.continuous_tf(method)
        num = np.trim_zeros(np.atleast_1d(np.squeeze(tf.num[0][0])), "f")
        den = np.atleast_1d(np.squeeze(tf.den[0][0]))
        num, den = num / den[0], den / den[0]

        def poly(c):
            n = len(c) - 1
            terms = []
            for i, a in enumerate(c):
                p = n - i
                s = "" if p == 0 else ("s" if p == 1 else f"s^{p}")
                terms.append(f"{a:.4g}{' ' + s if s else ''}" if not (p and a == 1) else s)
            return " + ".join(terms).replace("+ -", "- ")

        return f"e^{{-{self.delay:.3f} s}} ({poly(num)}) / ({poly(den)})"


def _ls_b_x0(A, C, ud, y):
    """Least squares for B, x0 and an output offset c, given A, C and the delayed input.

    ``y(k) = C A^k x0 + sum_i C A^(k-1-i) B ud(i) + c`` (D = 0), linear in (B, x0, c).
    """
    n, N = A.shape[0], len(y)
    Ok = np.empty((N, n))
    Phi = np.empty((N, n))
    Xm = np.zeros((n, n))
    Ak = np.eye(n)
    for k in range(N):
        Ok[k] = C[0] @ Ak
        Phi[k] = C[0] @ Xm
        Xm = A @ Xm
        Xm[np.arange(n), np.arange(n)] += ud[k]
        Ak = A @ Ak
    R = np.hstack([Phi, Ok, np.ones((N, 1))])
    theta, *_ = np.linalg.lstsq(R, y, rcond=None)
    return theta[:n].reshape(n, 1), theta[n:2 * n], theta[-1], R @ theta


def _has_rhp_real_zero(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> bool:
    """Whether C (zI - A)^-1 B has a real zero above 1."""
    from scipy.signal import ss2tf

    num = np.trim_zeros(np.real(ss2tf(A, B, C, np.zeros((1, 1)))[0][0]), "f")
    if num.size < 2:
        return False
    z = np.roots(num)
    return bool(np.any((np.abs(z.imag) < 1e-9) & (z.real > 1.0)))


def _oe_refine(A, B, C, ud, y):
    """Output-error refinement of an order-n model (prediction-error step after the subspace
    estimate): minimise ||y - (b(q)/a(q)) ud - c|| over a, b, the initial filter state and
    the offset c (scipy least_squares from the subspace estimate).

    Returns (A, B, C, y_hat) of the refined model (observable canonical realisation).
    """
    from scipy.optimize import least_squares
    from scipy.signal import lfilter, lfilter_zi, ss2tf

    n = A.shape[0]
    num, den = ss2tf(A, B, C, np.zeros((1, 1)))
    b0 = np.real(num[0][1:]) / den[0]  # D = 0: num[0] = 0
    a0 = np.real(den[1:]) / den[0]
    z0 = lfilter_zi(np.r_[0.0, b0], np.r_[1.0, a0]) * ud[0]

    def sim(th):
        a, b, z, c = th[:n], th[n:2 * n], th[2 * n:3 * n], th[-1]
        return lfilter(np.r_[0.0, b], np.r_[1.0, a], ud, zi=z)[0] + c

    th0 = np.concatenate([a0, b0, z0, [np.mean(y) - np.mean(sim(np.r_[a0, b0, z0, 0.0]))]])
    sol = least_squares(lambda th: sim(th) - y, th0, method="lm", x_scale="jac")
    a, b = sol.x[:n], sol.x[n:2 * n]
    # observable canonical form of b(q^-1) q^-1 / a(q^-1)
    Ao = np.zeros((n, n))
    Ao[:, 0] = -a
    Ao[:-1, 1:] = np.eye(n - 1)
    Bo = b.reshape(n, 1)
    Co = np.zeros((1, n))
    Co[0, 0] = 1.0
    return Ao, Bo, Co, sim(sol.x)


def fir_delay(u: np.ndarray, y: np.ndarray, n_taps: int, z: float = 4.0) -> tuple[int, np.ndarray]:
    """Input delay from a least-squares FIR model: the first tap significant at ``z`` sigma.

    Returns ``(d, h)``: the delay d (first significant tap minus one: the zero-order hold
    takes one sample) and the FIR estimate ``h``.
    """
    N = len(u)
    Phi = np.ones((N - n_taps, n_taps + 1))
    for i in range(n_taps):
        Phi[:, i] = u[n_taps - i:N - i]
    yy = y[n_taps:]
    theta, *_ = np.linalg.lstsq(Phi, yy, rcond=None)
    res = yy - Phi @ theta
    s2 = res @ res / (len(yy) - n_taps - 1)
    sd = np.sqrt(s2 * np.diag(np.linalg.inv(Phi.T @ Phi)))
    h = theta[:n_taps]
    sig = np.abs(h) > z * sd[:n_taps]
    first = int(np.argmax(sig)) if sig.any() else 1
    return max(first - 1, 0), h


def _hankel(x: np.ndarray, s: int, n_cols: int, start: int) -> np.ndarray:
    """Block Hankel matrix (s rows) of a scalar signal: row i is x[start+i : start+i+n_cols]."""
    return np.stack([x[start + i:start + i + n_cols] for i in range(s)])


def po_moesp(u: np.ndarray, y: np.ndarray, order: int, s: int):
    """A, C and the singular values of a SISO model by PO-MOESP.

    Past inputs and outputs are the instruments (Verhaegen & Verdult 2007, §9.6): with the
    LQ factorisation of ``[U_f; Z_p; Y_f]``, the column space of ``L32`` estimates the
    extended observability matrix; A follows from its shift invariance, C is its first row.
    """
    N = len(u) - 2 * s + 1
    Uf, Yf = _hankel(u, s, N, s), _hankel(y, s, N, s)
    Zp = np.vstack([_hankel(u, s, N, 0), _hankel(y, s, N, 0)])
    Rt = np.linalg.qr(np.vstack([Uf, Zp, Yf]).T, mode="r")  # H = L Q with L = Rt^T
    L = Rt.T
    L32 = L[3 * s:4 * s, s:3 * s]
    Uo, sv, _ = np.linalg.svd(L32, full_matrices=False)
    Gam = Uo[:, :order] * np.sqrt(sv[:order])
    A = np.linalg.lstsq(Gam[:-1], Gam[1:], rcond=None)[0]
    return A, Gam[:1], sv


def identify(u: np.ndarray, y: np.ndarray, dt: float, *, order: int = 2, max_delay: int = 20,
             horizon: int = 10, method: Literal["po-moesp", "nfoursid"] = "po-moesp",
             delay: Literal["fir", "search"] | int = "search", fir_taps: int = 100,
             refine: bool = True, minimum_phase: bool = True) -> IdentifiedModel:
    """Identify ``y = G(q) q^-d u`` (closed loop, set-point to position) from one record.

    Parameters
    ----------
    u : (T,)
        Set-point x_sp [m], sampled at ``dt``.
    y : (T,)
        Measured position x_m [m] at the same instants.
    dt : float
        Sampling time [s] (e.g. 0.05 s, t_ILC of §9.4.4).
    order : int
        Model order (2 for eq. 9.12).
    max_delay : int
        Largest delay tried [samples].
    horizon : int
        Past/future horizon s (block rows) of the subspace method.
    method : {"po-moesp", "nfoursid"}
        Subspace step: this module's PO-MOESP, or ``nfoursid.NFourSID`` (same method, slower).
    delay : {"fir", "search"} or int
        ``"fir"``: first significant tap of a least-squares FIR model (:func:`fir_delay`),
        ``"search"`` (default): the delay in 0..max_delay with the smallest simulation error
        after the output-error refinement, or a given number of samples.  (The FIR test is
        weak with slowly varying set-points.)
    fir_taps : int
        Length of the FIR model for ``delay="fir"`` (cover the settling time).
    refine : bool
        Output-error refinement of each subspace estimate (recommended: it makes the delay
        search sharp).
    minimum_phase : bool
        Reject candidates with a real zero z > 1 (a right-half-plane zero in s): with slowly
        varying set-points an order-n model with one or two samples less delay fits almost as
        well through such a zero (a Pade-like mimic of the dead time), which is not physical
        for a set-point -> position loop.  Sampling zeros near z = -1 are not affected.
    """
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if u.shape != y.shape:
        raise ValueError(f"u and y must have the same length; got {u.shape} and {y.shape}")
    if len(u) < 20 * (order + horizon):
        raise ValueError(f"{len(u)} samples are too few for order {order}, horizon {horizon}")
    if delay == "fir":
        candidates = [min(fir_delay(u, y, fir_taps)[0], max_delay)]
    elif delay == "search":
        candidates = list(range(max_delay + 1))
    elif isinstance(delay, int) and delay >= 0:
        candidates = [delay]
    else:
        raise ValueError(f"delay = {delay!r}, must be 'fir', 'search' or an int >= 0")
    best = None
    errors = {}
    for d in candidates:
        # before the record the set-point is taken to have held its first value (hover)
        ud = np.concatenate([np.full(d, u[0]), u])[: len(u)]
        ud0, y0 = ud - ud.mean(), y - y.mean()  # the subspace step needs no offsets
        if method == "nfoursid":
            import pandas as pd
            from nfoursid.nfoursid import NFourSID

            sid = NFourSID(pd.DataFrame({"u": ud0, "y": y0}), output_columns=["y"],
                           input_columns=["u"], num_block_rows=horizon)
            sid.subspace_identification()
            ss, _ = sid.system_identification(rank=order)
            A, C = np.asarray(ss.a), np.asarray(ss.c)
            sv = np.diag(sid.R32_decomposition.eigenvalues)
        elif method == "po-moesp":
            A, C, sv = po_moesp(ud0, y0, order, horizon)
        else:
            raise ValueError(f"method = {method!r}, must be 'po-moesp' or 'nfoursid'")
        if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
            continue  # unstable fit: not the closed loop we look for
        B, _, _, y_hat = _ls_b_x0(A, C, ud, y)
        if refine:
            A, B, C, y_hat = _oe_refine(A, B, C, ud, y)
            if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
                continue
        if minimum_phase and _has_rhp_real_zero(A, B, C):
            continue  # a zero at z > 1 (s > 0) mimics extra delay: let the delay explain it
        err = float(np.linalg.norm(y - y_hat))
        errors[d] = err
        if best is None or err < best[0]:
            best = (err, d, A, B, C, sv)
    if best is None:
        raise RuntimeError("identification failed: no stable model for any delay")
    err, d, A, B, C, sv = best
    fit = 100.0 * (1.0 - err / np.linalg.norm(y - y.mean()))
    return IdentifiedModel(A, B, C, np.zeros((1, 1)), float(dt), int(d), float(fit),
                           np.asarray(sv), errors)

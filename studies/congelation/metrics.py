"""Error norms and amplitude spectrum used by Tables 3.1 / 4.1 and Figs. 3.6 / 4.5.

The thesis does not define its "Error 2-norm" (Tables 3.1, 4.1). Its numbers bound the
reading: ``||e||_2 / ||e||_inf`` is 63 for Controller B of Table 3.1 and 55 for
Controller C of Table 4.1, so a continuous L2 norm :math:`\\sqrt{\\int_0^T |e|^2 dt}` would
need a horizon of at least 63**2 ~ 4,000 s (3,000 s for 4.1) -- far beyond what the
figures show. Both tables are consistent with the *vector 2-norm of the logged samples*
(MATLAB ``norm(e)``), :math:`\\sqrt{\\sum_k |e(t_k)|^2}`, which has the unit of e
(Table 4.1 writes rad/s). We report that (at a stated log step) as the primary number,
plus the continuous L2 norm and the RMS, which do not depend on the log step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ErrorNorms", "error_norms", "single_sided_spectrum"]


@dataclass(frozen=True)
class ErrorNorms:
    """Error norms of one run.

    Attributes
    ----------
    l2_samples : float
        :math:`\\sqrt{\\sum_k |e_k|^2}` over the log grid (the thesis' :math:`\\|e\\|_2`).
    linf : float
        :math:`\\max_k |e_k|` (the thesis' :math:`\\|e\\|_\\infty`).
    l2 : float
        Continuous :math:`\\sqrt{\\int_0^T |e|^2 dt}` (trapezoid on the log grid).
    rms : float
        :math:`\\sqrt{\\frac{1}{T}\\int_0^T |e|^2 dt}`.
    dt_log : float
        Log step [s] of ``l2_samples``.
    """

    l2_samples: float
    linf: float
    l2: float
    rms: float
    dt_log: float


def error_norms(t: ArrayLike, e: ArrayLike) -> ErrorNorms:
    """Norms of an error signal sampled on a uniform grid.

    Parameters
    ----------
    t : array_like, shape (N,)
        Uniform sample times [s].
    e : array_like, shape (N,) or (N, n)
        Error samples; for vectors :math:`|e_k|` is the Euclidean norm of sample k
        (the "error 2-norm" plotted in Fig. 4.3).
    """
    tt = np.asarray(t, dtype=float)
    ee = np.asarray(e, dtype=float)
    mag = np.abs(ee) if ee.ndim == 1 else np.linalg.norm(ee, axis=1)
    if mag.shape[0] != tt.shape[0] or tt.shape[0] < 2:
        raise ValueError(f"error_norms: t has {tt.shape[0]} samples, e has {mag.shape[0]}")
    dts = np.diff(tt)
    if not np.allclose(dts, dts[0], rtol=1e-6, atol=1e-12):
        raise ValueError("error_norms: t must be a uniform grid")
    T = tt[-1] - tt[0]
    sq = mag**2
    integral = float(np.sum(0.5 * (sq[1:] + sq[:-1]) * dts))
    return ErrorNorms(
        l2_samples=float(np.sqrt(np.sum(sq))),
        linf=float(np.max(mag)),
        l2=float(np.sqrt(integral)),
        rms=float(np.sqrt(integral / T)),
        dt_log=float(dts[0]),
    )


def single_sided_spectrum(
    u: ArrayLike, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Single-sided amplitude spectrum (Figs. 3.6, 4.5), MATLAB ``fft`` example style.

    .. math:: P_1(f_k) = \\frac{2}{N}|U_k|, \\; k = 1..N/2-1, \\qquad
        P_1(0) = |U_0|/N

    Returns frequencies [Hz] and amplitudes [unit of u].
    """
    uu = np.asarray(u, dtype=float)
    N = uu.shape[0]
    U = np.fft.rfft(uu)
    P1 = np.abs(U) / N
    P1[1:] *= 2.0
    if N % 2 == 0:
        P1[-1] /= 2.0  # Nyquist bin is not doubled
    f = np.fft.rfftfreq(N, d=dt)
    return f, P1

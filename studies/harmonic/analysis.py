"""Harmonic analysis of sampled signals and harmonic synthesis (thesis eqs. 5.7-5.9, Alg. 1).

Pure functions; the window must hold an integer number of periods of ``omega`` (checked),
so that the rectangle rule of eqs. (5.8)-(5.9) is exact for every harmonic of ``omega``
below the Nyquist frequency (it is then one DFT bin, see :func:`harmonics_fft`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from studies.harmonic.core import Array


def _check_window(t: Array, omega: float, rtol: float) -> tuple[float, int]:
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0):
        raise ValueError("t must be uniformly sampled")
    span = dt * t.size
    n_periods = span * omega / (2 * np.pi)
    if abs(n_periods - round(n_periods)) > rtol * max(1.0, n_periods):
        raise ValueError(f"window of {span:.6g} s holds {n_periods:.4f} periods of "
                         f"omega = {omega:.6g} rad/s; must be an integer number")
    return dt, int(round(n_periods))


def harmonic_coefficients(y: ArrayLike, t: ArrayLike, omega: float,
                          rtol: float = 1e-6) -> Array:
    """Cosine and sine coefficients of ``y`` at ``omega``, eqs. (5.8)-(5.9).

    .. math:: y_c = \\frac{2}{T_p}\\int_0^{T_p} y \\cos(\\omega t)\\,dt, \\quad
              y_s = \\frac{2}{T_p}\\int_0^{T_p} y \\sin(\\omega t)\\,dt

    Parameters
    ----------
    y : (n,) or (n, p) samples at the times ``t`` (a half-open window ``[t0, t0 + k T_p)``).
    t : (n,) uniform sample times [s] (absolute: the phase reference is ``t = 0``).
    omega : analysed angular frequency [rad/s].

    Returns
    -------
    ndarray, shape (2p,): ``[y_c; y_s]`` (stacked convention of :mod:`studies.harmonic.core`).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float).reshape(t.size, -1)
    _check_window(t, omega, rtol)
    c, s = np.cos(omega * t), np.sin(omega * t)
    y_c = 2.0 * (c @ y) / t.size  # eq. (5.8), rectangle rule over whole periods
    y_s = 2.0 * (s @ y) / t.size  # eq. (5.9)
    return np.concatenate([y_c, y_s])


def harmonics_fft(y: ArrayLike, t: ArrayLike, omega: float, rtol: float = 1e-6) -> Array:
    """Same as :func:`harmonic_coefficients` through an FFT (the thesis' "real-time FFT")."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float).reshape(t.size, -1)
    _, n_periods = _check_window(t, omega, rtol)
    F = np.fft.rfft(y, axis=0)[n_periods]  # bin k = n_periods is omega, phase from t[0]
    phasor = 2.0 * F / t.size * np.exp(-1j * omega * t[0])  # = y_c - j y_s
    return np.concatenate([phasor.real, -phasor.imag])


def synthesize(U: ArrayLike, t: ArrayLike, omega: float) -> Array:
    """Time-domain signal from harmonics, Algorithm 1 step 3 / eq. (5.7).

    ``u_j(t) = u_cj cos(omega t) + u_sj sin(omega t)``; ``U = [u_c; u_s]`` (2m,).
    Returns shape (n, m).
    """
    U = np.asarray(U, dtype=float)
    m = U.size // 2
    t = np.asarray(t, dtype=float)
    return np.outer(np.cos(omega * t), U[:m]) + np.outer(np.sin(omega * t), U[m:])


def amplitude(Y: ArrayLike) -> Array:
    """Per-channel amplitude ``sqrt(y_c^2 + y_s^2)`` of a stacked harmonic vector."""
    Y = np.asarray(Y, dtype=float)
    p = Y.size // 2
    return np.hypot(Y[:p], Y[p:])


def signed_amplitude(Y: ArrayLike) -> Array:
    """Amplitude with the sign of the cosine coefficient (how Table 6.1 reports loads)."""
    Y = np.asarray(Y, dtype=float)
    p = Y.size // 2
    return np.where(Y[:p] < 0, -1.0, 1.0) * amplitude(Y)

"""Harmonic transfer function (HTF) of an LTP system from truncated Toeplitz blocks.

Thesis Section 5.2.1, eqs. (5.19)-(5.29), and Section 6.4.1, eqs. (6.40)-(6.45).

An LTP system ``x' = A(t)x + B(t)u, y = C(t)x + D(t)u`` with period ``2 pi / omega`` is
described by the complex Fourier coefficients ``A_n`` of ``A(t) = sum_n A_n e^{j n omega t}``
(eq. 5.19). Harmonics ``-K..K`` are kept (``2K+1`` block rows; ``K`` is ``order``); the
thesis' 3x3 block truncation of eq. (6.54) is ``order = 1``.

Block ``(n, m)`` of a Toeplitz matrix is ``A_{n-m}`` (eq. 5.23) and ``N = blkdiag(j n omega I)``,
so that the s = 0 harmonic transfer matrix (HTM) is ``G(0) = C (N - A)^{-1} B + D`` (5.29).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from studies.harmonic.core import Array

CArray = NDArray[np.complex128]
Coeffs = Mapping[int, NDArray]


def fourier_coefficients(M_of_t: Callable[[float], NDArray], omega: float, n_max: int,
                         n_samples: int = 64) -> dict[int, CArray]:
    """Complex Fourier coefficients ``M_n``, ``|n| <= n_max``, of a periodic matrix function.

    ``M(t) = sum_n M_n exp(j n omega t)`` (eq. 5.19); computed by an FFT of ``n_samples``
    uniform samples over one period (exact for trigonometric polynomials of degree
    ``< n_samples / 2``). For the trigonometric form (5.24) the coefficients are
    ``M_k = (M_kc - j M_ks)/2``, ``M_-k = (M_kc + j M_ks)/2`` (eq. 5.26).
    """
    if n_samples <= 2 * n_max:
        raise ValueError(f"n_samples = {n_samples}, must be > 2 * n_max = {2 * n_max}")
    t = 2 * np.pi / omega * np.arange(n_samples) / n_samples
    samples = np.stack([np.atleast_2d(np.asarray(M_of_t(tk), dtype=float)) for tk in t])
    F = np.fft.fft(samples, axis=0) / n_samples  # F[n] = mean(M(t) e^{-j n w t})
    return {n: F[n % n_samples] for n in range(-n_max, n_max + 1)}


def toeplitz(coeffs: Coeffs, order: int, shape: tuple[int, int]) -> CArray:
    """Truncated block Toeplitz matrix, block ``(n, m) = M_{n-m}``, ``n, m = -K..K`` (5.23)."""
    r, c = shape
    size = 2 * order + 1
    out = np.zeros((size * r, size * c), dtype=complex)
    for i, n in enumerate(range(-order, order + 1)):
        for k, m in enumerate(range(-order, order + 1)):
            blk = coeffs.get(n - m)
            if blk is not None:
                out[i * r:(i + 1) * r, k * c:(k + 1) * c] = blk
    return out


def htm(A: Coeffs, B: Coeffs, C: Coeffs, D: Coeffs, omega: float, order: int,
        s: complex = 0.0) -> CArray:
    """Truncated HTF ``G(s) = C [s I - (A - N)]^{-1} B + D``, eq. (5.27); HTM at s = 0 (5.29).

    Parameters
    ----------
    A, B, C, D : mapping harmonic index -> complex matrix
        Fourier coefficients (missing keys are zero). ``A[0]`` fixes the dimensions.
    omega : float
        Fundamental frequency of the periodic system [rad/s].
    order : int
        Truncation ``K``: harmonics ``-K..K`` are kept.
    s : complex
        EMP modulation (eq. 5.20); ``0`` gives the HTM.

    Returns
    -------
    ndarray, shape ((2K+1) n_y, (2K+1) n_u); block ``(n, m)`` maps input harmonic m to
    output harmonic n (index from ``-K``).
    """
    n_x = A[0].shape[0]
    n_u = B[0].shape[1] if 0 in B else next(iter(B.values())).shape[1]
    n_y = C[0].shape[0] if 0 in C else next(iter(C.values())).shape[0]
    cal_A = toeplitz(A, order, (n_x, n_x))  # eq. (5.23)
    cal_B = toeplitz(B, order, (n_x, n_u))
    cal_C = toeplitz(C, order, (n_y, n_x))
    cal_D = toeplitz(D, order, (n_y, n_u))
    cal_N = np.kron(np.diag(1j * omega * np.arange(-order, order + 1)), np.eye(n_x))
    size = cal_A.shape[0]
    X = np.linalg.solve(s * np.eye(size) - (cal_A - cal_N), cal_B)  # eq. (5.27)
    return cal_C @ X + cal_D


def htm_block(G: CArray, n: int, m: int, order: int, n_y: int, n_u: int) -> CArray:
    """Block ``G_{n,m}`` (output harmonic n, input harmonic m) of a truncated HTM (6.42)."""
    i, k = n + order, m + order
    return G[i * n_y:(i + 1) * n_y, k * n_u:(k + 1) * n_u]


def t_from_htm(G: CArray, order: int, n_y: int, n_u: int, n_out: int = 1,
               n_in: int = 1) -> Array:
    """Real T-matrix from HTM blocks: ``[Y_c; Y_s] = T [U_c; U_s]`` (or ``T U_0``).

    * ``n_in = 0`` (constant input ``U_0``, eqs. 6.40-6.45):
      ``Y_c = 2 Re G_{n,0} U_0``, ``Y_s = -2 Im G_{n,0} U_0``.
      Eq. (6.45) prints ``+Im``; the sign here makes ``Y_s`` the sine coefficient of
      eq. (5.9), and only flips the sign of the ``Y_s`` rows.
    * ``n_in >= 1`` (input ``U_c cos + U_s sin``): the input phasors are
      ``U_{+n} = (U_c - j U_s)/2``, ``U_{-n} = conj``, so
      ``Y_c - j Y_s = 2 Y_n = (G_{n,n} + G_{n,-n})U_c - j (G_{n,n} - G_{n,-n}) U_s``.
      For an LTI system ``G_{n,-n} = 0`` and this is eq. (5.14).
    """
    if n_in == 0:
        G10 = htm_block(G, n_out, 0, order, n_y, n_u)
        return np.vstack([2 * G10.real, -2 * G10.imag])  # eq. (6.45), sine sign of (5.9)
    Gp = htm_block(G, n_out, n_in, order, n_y, n_u)
    Gm = htm_block(G, n_out, -n_in, order, n_y, n_u)
    Pc = Gp + Gm  # phasor of Y per unit U_c:  Y_c - j Y_s = Pc U_c + Ps U_s
    Ps = -1j * (Gp - Gm)
    return np.block([[Pc.real, Ps.real], [-Pc.imag, -Ps.imag]])


def truncation_convergence(A: Coeffs, B: Coeffs, C: Coeffs, D: Coeffs, omega: float,
                           orders: list[int], n_out: int = 1, n_in: int = 1
                           ) -> tuple[list[Array], list[float]]:
    """T-matrices for increasing truncation orders and the change from one to the next.

    Returns the list of T-matrices and ``||T_K - T_{K_last}|| / ||T_{K_last}||`` (Frobenius),
    the relative distance to the finest truncation, which should decrease with K.
    """
    n_y = (C[0] if 0 in C else next(iter(C.values()))).shape[0]
    n_u = (B[0] if 0 in B else next(iter(B.values()))).shape[1]
    Ts = [t_from_htm(htm(A, B, C, D, omega, K), K, n_y, n_u, n_out, n_in) for K in orders]
    ref = Ts[-1]
    errs = [float(np.linalg.norm(Tk - ref) / np.linalg.norm(ref)) for Tk in Ts]
    return Ts, errs

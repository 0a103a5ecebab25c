"""Harmonic control (HC) core: T-matrix, HC laws, steady-state gain and bounds (thesis Ch. 5).

Pure functions on NumPy arrays; no state, no I/O, no randomness.

Conventions
-----------
* A real harmonic vector of a signal with ``p`` channels is stacked **cosines first**,
  ``Y = [y_c; y_s]`` (``2p``), matching eqs. (6.45) and (7.23). The thesis' eq. (5.15)
  interleaves ``[y_c1, y_s1, y_c2, ...]``; :func:`t_matrix` builds either layout.
* With ``y(t) = y_c cos(wt) + y_s sin(wt)`` the complex phasor is ``y_c - j y_s`` and
  ``y_c - j y_s = G(jw) (u_c - j u_s)``; this is what eq. (5.14) encodes.
* ``K`` is the gain of eq. (5.43), ``K = -(T'QT + R)^-1 T'Q`` (negative sign), so that the
  law is ``U(k+1) = K (Y(k) - T U(k))`` (Algorithm 1, step 2). Eq. (5.42) prints
  ``-T K U(k)``; dimensionally it must be ``-K T U(k)``, which is what we implement.
  Eqs. (5.47) and (6.48) use the opposite sign, ``K_648 = -K``.

References
----------
Thesis Ch. 5, Sections 5.2-5.5; Patt et al. (2005) [150]; Lovera et al. [151].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def t_matrix(G_jw: ArrayLike, layout: str = "stacked") -> Array:
    """Real T-matrix of an LTI system at one harmonic, eqs. (5.14) and (5.17).

    Parameters
    ----------
    G_jw : array_like, complex, shape (p, m) or scalar
        Frequency response ``G(j w_h)``.
    layout : {"stacked", "interleaved"}
        ``"stacked"``: ``[Y_c; Y_s] = T [U_c; U_s]`` (the convention of this package).
        ``"interleaved"``: the block layout of eq. (5.17), one 2x2 block (5.14) per pair.

    Returns
    -------
    ndarray, shape (2p, 2m)

    Notes
    -----
    .. math:: T_{ij} = \\begin{bmatrix} \\Re g_{ij} & \\Im g_{ij} \\\\
              -\\Im g_{ij} & \\Re g_{ij} \\end{bmatrix}      \\quad (5.14)
    """
    G = np.atleast_2d(np.asarray(G_jw, dtype=complex))
    Gr, Gi = G.real, G.imag
    T = np.block([[Gr, Gi], [-Gi, Gr]])  # eq. (5.14), stacked over channels
    if layout == "stacked":
        return T
    if layout == "interleaved":
        p, m = G.shape
        rows = np.ravel(np.column_stack([np.arange(p), p + np.arange(p)]))
        cols = np.ravel(np.column_stack([np.arange(m), m + np.arange(m)]))
        return T[np.ix_(rows, cols)]  # eq. (5.17)
    raise ValueError(f"layout = {layout!r}, expected 'stacked' or 'interleaved'")


def complex_to_real(E: ArrayLike) -> Array:
    """Real representation ``[[Re E, Im E], [-Im E, Re E]]`` of a complex matrix (= T-matrix)."""
    return t_matrix(E, layout="stacked")


def real_to_complex(T: ArrayLike) -> NDArray[np.complex128]:
    """Inverse of :func:`complex_to_real` (assumes the block structure of eq. 7.29)."""
    T = np.asarray(T, dtype=float)
    p, m = T.shape[0] // 2, T.shape[1] // 2
    return T[:p, :m] + 1j * T[:p, m:]


def t_matrix_gain(T: ArrayLike) -> Array:
    """Gain of the baseline T-matrix law, ``-T^+`` (eq. 5.32 and its footnote).

    ``U(k+1) = U(k) - T^+ Y(k)``; the Moore-Penrose pseudo-inverse equals ``T^{-1}`` when T
    is square and invertible and ``(T'T)^{-1} T'`` when it has full column rank.
    """
    return -np.linalg.pinv(np.asarray(T, dtype=float))  # eq. (5.32)


def lq_gain(T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> Array:
    """LQ-based HC gain ``K = -(T'QT + R)^{-1} T'Q``, eqs. (5.39) and (5.43).

    Parameters
    ----------
    T : (2p, 2m) T-matrix (or any real steady-state gain, e.g. the 4x3 ABS matrix).
    Q : (2p, 2p) output weight, ``Q = Q' >= 0``.
    R : (2m, 2m) control weight, ``R = R' >= 0``. ``T'QT + R`` must be invertible.

    Returns
    -------
    K : (2m, 2p)
    """
    T, Q, R = (np.asarray(a, dtype=float) for a in (T, Q, R))
    V = T.T @ Q @ T + R  # eq. (5.39)
    return -np.linalg.solve(V, T.T @ Q)  # eq. (5.43)


def hc_update(U_k: ArrayLike, Y_k: ArrayLike, T: ArrayLike, K: ArrayLike) -> Array:
    """One step of the LQ-based HC law, Algorithm 1 step 2 / eq. (5.42).

    .. math:: U(k+1) = K \\,(Y(k) - T U(k)) = -K T U(k) + K Y(k)

    With ``K = -T^+`` (:func:`t_matrix_gain`) and full-column-rank T this is eq. (5.32).
    """
    U_k, Y_k, T, K = (np.asarray(a, dtype=float) for a in (U_k, Y_k, T, K))
    return K @ (Y_k - T @ U_k)  # eq. (5.42), D_hat = Y - T U (eq. 5.44)


def steady_state_model(U: ArrayLike, T: ArrayLike, D: ArrayLike) -> Array:
    """Quasi-steady harmonic model ``Y = T U + D``, eqs. (5.16) and (5.30)."""
    return np.asarray(T, dtype=float) @ np.asarray(U, dtype=float) + np.asarray(D, dtype=float)


def a_t_matrix(T: ArrayLike, K: ArrayLike) -> Array:
    """Closed-loop map ``[Y(k+1); U(k+1)] = A_T [Y(0); U(0)]``, eqs. (5.45)-(5.47).

    Written with the gain of eq. (5.43); with ``K_648 = -K`` it is exactly eq. (5.47):

    .. math:: A_T = \\begin{bmatrix} I - T K_{648} & T (K_{648} T - I) \\\\
              -K_{648} & K_{648} T \\end{bmatrix}

    ``A_T`` is idempotent: the optimum is reached after the first update.
    """
    T, K = np.asarray(T, dtype=float), np.asarray(K, dtype=float)
    Kp = -K  # sign convention of eqs. (5.47), (6.48)
    n_y, n_u = T.shape
    top = np.hstack([np.eye(n_y) - T @ Kp, T @ (Kp @ T - np.eye(n_u))])  # eq. (5.47)
    bottom = np.hstack([-Kp, Kp @ T])
    return np.vstack([top, bottom])


def k_lq(T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> Array:
    """Steady-state gain ``Y_opt = K_LQ D`` of the LQ law, eqs. (5.48)-(5.49).

    .. math:: K_{LQ} = Q^{-1} (Q^{-1} + T R^{-1} T^T)^{-1}

    Q and R must be invertible. Equal to ``I + T K`` with K of eq. (5.43) (Woodbury).
    """
    T, Q, R = (np.asarray(a, dtype=float) for a in (T, Q, R))
    Qi = np.linalg.inv(Q)
    return Qi @ np.linalg.inv(Qi + T @ np.linalg.solve(R, T.T))  # eq. (5.49)


def output_bound(T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> float:
    """Gain of the output bound ``||Y|| <= b ||D||``, eq. (5.50).

    .. math:: b = \\frac{\\sigma_{max}(R)}{\\sigma_{min}(Q)\\,\\sigma_i(T T^T)},
              \\quad i = \\min(2p, 2m)

    It bounds the part of D in the column space of T; a component of D orthogonal to
    range(T) cannot be attenuated by any law (see the tests).
    """
    T, Q, R = (np.asarray(a, dtype=float) for a in (T, Q, R))
    i = min(T.shape)
    s_TTt = np.linalg.svd(T @ T.T, compute_uv=False)
    s_Q = np.linalg.svd(Q, compute_uv=False)
    s_R = np.linalg.svd(R, compute_uv=False)
    return float(s_R[0] / (s_Q[-1] * s_TTt[i - 1]))  # eq. (5.50)


def spectral_radius(M: ArrayLike) -> float:
    """Spectral radius ``rho_s(M)`` (largest eigenvalue modulus)."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(M, dtype=float)))))


def robustness_rho(T_hat: ArrayLike, Delta_T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> float:
    """Exact ``rho_s(K_hat Delta_T)`` whose being < 1 is the stability test of eq. (5.54).

    ``K_hat`` is eq. (5.53) built on ``T_hat = T + Delta_T`` (eq. 5.51). Note that
    eqs. (5.53)-(5.55) write K_hat with a positive sign; the spectral radius is unaffected.
    """
    K_hat = lq_gain(T_hat, Q, R)
    return spectral_radius(K_hat @ np.asarray(Delta_T, dtype=float))  # eq. (5.54)


def robustness_bound(T: ArrayLike, Delta_T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> float:
    """Upper bound on ``rho_s(K_hat Delta_T)``, eq. (5.55).

    .. math:: \\rho_s(\\hat K \\Delta T) \\le
              \\frac{(\\sigma_{max}(T) + \\sigma_{max}(\\Delta T))\\,\\sigma_{max}(Q)\\,
              \\sigma_{max}(\\Delta T)}{\\sigma_{min}(R)}

    It uses ``||(T'QT + R)^{-1}|| <= 1 / sigma_min(R)``, which is loose when ``T'QT >> R``.
    """
    s = _smax
    R = np.asarray(R, dtype=float)
    s_min_R = np.linalg.svd(R, compute_uv=False)[-1]
    return float((s(T) + s(Delta_T)) * s(Q) * s(Delta_T) / s_min_R)  # eq. (5.55)


def submultiplicative_bound(T_hat: ArrayLike, Delta_T: ArrayLike, Q: ArrayLike,
                            R: ArrayLike) -> float:
    """The tighter bound ``sigma_max(K_hat) sigma_max(Delta_T) >= rho_s(K_hat Delta_T)``."""
    return float(_smax(lq_gain(T_hat, Q, R)) * _smax(Delta_T))


def delta_t_radius(T: ArrayLike, Q: ArrayLike, R: ArrayLike) -> float:
    """Admissible ``sigma_max(Delta T)`` that guarantees eq. (5.54), eq. (5.56).

    .. math:: \\sigma_{max}(\\Delta T) < -\\frac{\\sigma_{max}(T)}{2} + \\frac12
              \\sqrt{\\sigma_{max}(T)^2 + 4\\,\\sigma_{min}(R)/\\sigma_{max}(Q)}
    """
    R = np.asarray(R, dtype=float)
    rho = np.linalg.svd(R, compute_uv=False)[-1] / _smax(Q)  # rho of Remark 28
    sT = _smax(T)
    return float(-sT / 2 + 0.5 * np.sqrt(sT**2 + 4 * rho))  # eq. (5.56)


def _smax(M: ArrayLike) -> float:
    return float(np.linalg.svd(np.atleast_2d(np.asarray(M, dtype=float)), compute_uv=False)[0])

"""Synthetic helicopter with a mast vibration absorber (MVA) and ACSR, thesis Ch. 7.

The thesis' MASST model is not public. This stand-in has the same structure (Fig. 7.3):

* airframe: ``n`` lightly damped elastic modes (modal coordinates, unit modal mass),
  a few of them near N/rev; inputs are 7 forces = 3 hub forces ``w`` (where the rotor
  disturbance ``d`` and the MVA force ``w_M`` enter) + 4 gearbox-strut actuators ``u``;
  outputs are the 3 hub accelerations ``z`` (not measured) and 10 accelerometers ``y``;
  mode shapes are drawn once from a seeded generator (documented in docs/harmonic.md);
* MVA: two identical in-plane (x, y) tuned absorbers on the hub, tuned at N/rev, input
  hub acceleration, output force on the hub; closed as ``w = d + M z`` (eqs. 7.4-7.5).

Functions give the LFR blocks (7.4), T_u, T_d and T_u-bar (7.10)-(7.13), the decoupling
projector Pi (7.14)-(7.16), the HC / D-HC / PD-HC gains (7.2), (7.18), the steady-state
performance of Section 7.4.2 and the continuous-time LTI equivalent of the HC loop
(7.20)-(7.31) for the eigenvalue analysis of Section 7.4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from studies.harmonic.core import Array, complex_to_real, lq_gain

StateSpace = tuple[Array, Array, Array, Array]


@dataclass(frozen=True)
class AcsrParams:
    """Stand-in parameters (all ours; see docs/harmonic.md for the reasoning).

    Attributes
    ----------
    n_blades, Omega : rotor; N/rev is ``omega_N = n_blades * Omega`` [rad/s].
    mode_ratios : airframe natural frequencies / omega_N.
    zeta : airframe modal damping.
    m_mva : absorber mass per axis [kg]; ``zeta_mva`` its damping ratio (tuned at omega_N).
    hub_scale : modal participation of the hub relative to the other points.
    seed : generator of the mode shapes.
    """

    n_blades: int = 4
    Omega: float = 27.0
    mode_ratios: tuple[float, ...] = (0.5, 0.75, 1.3, 1.6, 2.2, 3.0)
    zeta: float = 0.02
    m_mva: float = 0.5
    zeta_mva: float = 0.01
    hub_scale: float = 1.0
    seed: int = 1

    @property
    def omega_N(self) -> float:
        """N/rev angular frequency [rad/s]."""
        return self.n_blades * self.Omega


N_HUB, N_STRUT, N_SENS = 3, 4, 10


def mode_shapes(p: AcsrParams) -> tuple[Array, Array, Array]:
    """Seeded mode shapes at the hub (3 x n), struts (4 x n) and sensors (10 x n)."""
    rng = np.random.default_rng(p.seed)
    n = len(p.mode_ratios)
    Phi_hub = p.hub_scale * rng.standard_normal((N_HUB, n)) / np.sqrt(n)
    Phi_strut = rng.standard_normal((N_STRUT, n)) / np.sqrt(n)
    Phi_sens = rng.standard_normal((N_SENS, n)) / np.sqrt(n)
    return Phi_hub, Phi_strut, Phi_sens


def airframe(p: AcsrParams) -> StateSpace:
    """Helicopter model P (eqs. 7.4, 7.32-7.33): inputs ``[w (3); u (4)]``, outputs ``[z; y]``.

    ``eta'' + 2 zeta w_i eta' + w_i^2 eta = Phi_F' F``, accelerations ``a = Phi_out eta''``.
    """
    Phi_hub, Phi_strut, Phi_sens = mode_shapes(p)
    wn = p.omega_N * np.asarray(p.mode_ratios)
    n = wn.size
    K2, C2 = np.diag(wn**2), np.diag(2 * p.zeta * wn)
    Bm = np.hstack([Phi_hub.T, Phi_strut.T])  # generalised forces of [w; u]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K2, -C2]])
    B = np.vstack([np.zeros((n, 7)), Bm])
    Phi_out = np.vstack([Phi_hub, Phi_sens])  # collocated hub accelerations first
    C = Phi_out @ np.hstack([-K2, -C2])  # a = Phi_out eta''
    D = Phi_out @ Bm
    return A, B, C, D


def mva(p: AcsrParams) -> StateSpace:
    """MVA model M: hub acceleration ``z`` (3) to force on the hub ``w_M`` (3), in-plane only.

    Relative absorber motion ``q'' + 2 zeta_M w_M q' + w_M^2 q = -a``; force on the hub
    ``m_M (2 zeta_M w_M q' + w_M^2 q)``; tuned at ``w_M = omega_N``.
    """
    wM, zM, m = p.omega_N, p.zeta_mva, p.m_mva
    A1 = np.array([[0.0, 1.0], [-wM**2, -2 * zM * wM]])
    A = np.kron(np.eye(2), A1)
    B = np.zeros((4, 3))
    B[1, 0] = B[3, 1] = -1.0
    C = np.zeros((3, 4))
    C[0, :2] = C[1, 2:] = m * np.array([wM**2, 2 * zM * wM])
    return A, B, C, np.zeros((3, 3))


def freq_resp(sys: StateSpace, w: float) -> NDArray[np.complex128]:
    """``C (jw I - A)^{-1} B + D``."""
    A, B, C, D = sys
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


def lfr_blocks(p: AcsrParams, w: float | None = None) -> dict[str, NDArray]:
    """Complex ``P_11, P_12, P_21, P_22`` and ``M`` at ``w`` (default N/rev), eq. (7.4)."""
    w = p.omega_N if w is None else w
    P = freq_resp(airframe(p), w)
    return {"P11": P[:3, :3], "P12": P[:3, 3:], "P21": P[3:, :3], "P22": P[3:, 3:],
            "M": freq_resp(mva(p), w)}


def t_matrices(p: AcsrParams) -> tuple[Array, Array, Array]:
    """Real ``T_u`` (7.10), ``T_d`` (7.11) and ``T_u-bar = P_22`` (7.13) at N/rev."""
    b = lfr_blocks(p)
    P11, P12, P21, P22, M = b["P11"], b["P12"], b["P21"], b["P22"], b["M"]
    S = np.linalg.inv(np.eye(3) - P11 @ M)
    T_u = P22 + P21 @ M @ S @ P12  # eq. (7.10)
    T_d = P21 @ (np.eye(3) + M @ S @ P11)  # eq. (7.11)
    return complex_to_real(T_u), complex_to_real(T_d), complex_to_real(P22)


def decoupling_projector(T_u: Array, T_u_bar: Array, rtol: float = 1e-8) -> tuple[Array, int]:
    """``Pi = I - V_r V_r'`` from the SVD of ``T_u - T_u-bar``, eqs. (7.14)-(7.16).

    Returns ``(Pi, r)``; ``r`` counts singular values above ``rtol * sigma_max``.
    """
    _, s, Vt = np.linalg.svd(T_u - T_u_bar)  # eq. (7.15)
    r = int(np.sum(s > rtol * s[0]))
    V_r = Vt[:r].T
    return np.eye(T_u.shape[1]) - V_r @ V_r.T, r  # eq. (7.16)


def gain(kind: str, T_u: Array, Pi: Array, w: float = 1e-2, w1: float = 0.0,
         w2: float = 0.0) -> Array:
    """``K_N`` of eq. (7.2), ``Q = I``, for ``kind`` in {"HC", "D-HC", "PD-HC"}.

    HC: ``R = w I``. D-HC: the control is constrained to ``range(Pi)`` (``U_par = 0``), i.e.
    the LQ gain of ``T_u Pi`` with ``R = w I``. PD-HC: ``R = w1 Pi'Pi + w2 (I-Pi)'(I-Pi)``
    (eq. 7.18).
    """
    n_y, n_u = T_u.shape
    Q = np.eye(n_y)
    if kind == "HC":
        return lq_gain(T_u, Q, w * np.eye(n_u))
    if kind == "D-HC":
        if w == 0.0:  # minimum-norm least squares on range(Pi), eq. (5.32) on T_u Pi
            return -np.linalg.pinv(T_u @ Pi, rcond=1e-9)  # drop the null space of Pi
        return lq_gain(T_u @ Pi, Q, w * np.eye(n_u))
    if kind == "PD-HC":
        I_Pi = np.eye(n_u) - Pi
        return lq_gain(T_u, Q, w1 * Pi.T @ Pi + w2 * I_Pi.T @ I_Pi)  # eq. (7.18)
    raise ValueError(f"kind = {kind!r}, expected 'HC', 'D-HC' or 'PD-HC'")


def steady_state(K_N: Array, T_u: Array, T_d: Array, D: Array, Pi: Array) -> dict[str, float]:
    """Steady state of ``U(k+1) = K_N (Y(k) - T_u U(k))`` on eq. (7.3) (Section 7.4.2).

    ``U = K_N T_d D``, ``Y = T_u U + T_d D``; attenuation ``1 - ||Y|| / ||T_d D||`` and the
    norms of ``U``, ``U_par = (I - Pi) U`` and ``U_perp = Pi U`` (eq. 7.17).
    """
    Y_bar = T_d @ D
    U = K_N @ Y_bar
    Y = T_u @ U + Y_bar
    return {"attenuation": float(1 - np.linalg.norm(Y) / np.linalg.norm(Y_bar)),
            "U": float(np.linalg.norm(U)), "U_par": float(np.linalg.norm(U - Pi @ U)),
            "U_perp": float(np.linalg.norm(Pi @ U))}


def helicopter_with_mva(p: AcsrParams) -> tuple[Array, Array, Array, Array, Array, Array]:
    """LTI model of Fig. 7.3 closed with the MVA: ``(A, B_d, B_u, C_y, D_yd, D_yu)``.

    States ``[airframe; MVA]``; ``w = d + C_M x_M`` (``D_M = 0``, no algebraic loop).
    """
    A, B, C, D = airframe(p)
    Am, Bm, Cm, _ = mva(p)
    Bw, Bu = B[:, :3], B[:, 3:]
    Cz, Cy = C[:3], C[3:]
    Dzw, Dzu, Dyw, Dyu = D[:3, :3], D[:3, 3:], D[3:, :3], D[3:, 3:]
    A_cl = np.block([[A, Bw @ Cm], [Bm @ Cz, Am + Bm @ Dzw @ Cm]])
    B_d = np.vstack([Bw, Bm @ Dzw])
    B_u = np.vstack([Bu, Bm @ Dzu])
    C_y = np.hstack([Cy, Dyw @ Cm])
    return A_cl, B_d, B_u, C_y, Dyw, Dyu


def hc_compensator(K_N: Array, omega: float, dt_update: float) -> tuple[Array, Array, Array]:
    """LTI equivalent of the continuous HC law (7.20)-(7.24) with ``K_M = I``.

    ``Y_N' = [cos; sin] (x) y``, ``u = (2/Dt) [cos, sin] (x) I  K_N Y_N``. With
    ``zeta = (Y_c - j Y_s) e^{j w t}`` (the Lyapunov transformation of eqs. 7.25-7.26) the
    modulation cancels: ``zeta_1' = -w zeta_2 + y``, ``zeta_2' = w zeta_1``,
    ``u = (2/Dt) [K_a, -K_b] zeta``, with ``K_N = [[K_a, K_b], [-K_b, K_a]]`` (7.29). This is
    eqs. (7.30)-(7.31) up to the sign of the state; the transfer function is
    ``(2/Dt) (K_a s - w K_b) / (s^2 + w^2)``. Returns ``(A_c, B_c, C_c)``.
    """
    m2, p2 = K_N.shape
    m, p = m2 // 2, p2 // 2
    K_a, K_b = K_N[:m, :p], K_N[:m, p:]
    A_c = np.block([[np.zeros((p, p)), -omega * np.eye(p)], [omega * np.eye(p),
                                                             np.zeros((p, p))]])
    B_c = np.vstack([np.eye(p), np.zeros((p, p))])
    C_c = 2.0 / dt_update * np.hstack([K_a, -K_b])
    return A_c, B_c, C_c


def closed_loop_matrix(p: AcsrParams, K_N: Array, dt_update: float) -> Array:
    """State matrix of helicopter + MVA + continuous HC (7.30)-(7.31), ``u = C_c zeta``."""
    A, _, B_u, C_y, _, D_yu = helicopter_with_mva(p)
    A_c, B_c, C_c = hc_compensator(K_N, p.omega_N, dt_update)
    return np.block([[A, B_u @ C_c], [B_c @ C_y, A_c + B_c @ D_yu @ C_c]])


def open_loop_mva_eigs(p: AcsrParams) -> NDArray:
    """The two upper-half-plane eigenvalues that the MVA adds to the airframe (no HC)."""
    lam = np.linalg.eigvals(helicopter_with_mva(p)[0])
    lam_af = np.linalg.eigvals(airframe(p)[0])
    up = lam[lam.imag > 0]
    dist = np.min(np.abs(up[:, None] - lam_af[None, :]), axis=1)
    return up[np.argsort(-dist)[:2]]


def track_mva_eigs(p: AcsrParams, K_N: Array, dts: NDArray) -> NDArray:
    """Closed-loop MVA eigenvalues vs update time, by continuation from the open loop.

    ``dts`` must decrease; the path starts at ``Dt = 1e3 dts[0]`` (HC almost off) and
    follows each open-loop MVA eigenvalue by nearest neighbour. Returns (len(dts), 2).
    """
    grid = np.concatenate([dts[0] * np.geomspace(1e3, 1.0, 30)[:-1], dts])
    cur = open_loop_mva_eigs(p)
    out = []
    for dt in grid:
        lam = np.linalg.eigvals(closed_loop_matrix(p, K_N, dt))
        lam = lam[lam.imag > 0]
        cur = np.array([lam[np.argmin(np.abs(lam - c))] for c in cur])
        out.append(cur)
    return np.array(out[-len(dts):])


def max_real_eig(p: AcsrParams, K_N: Array, dt_update: float) -> float:
    """Largest real part over all closed-loop eigenvalues (7.30)-(7.31)."""
    return float(np.max(np.linalg.eigvals(closed_loop_matrix(p, K_N, dt_update)).real))


def disturbance(p: AcsrParams) -> Array:
    """Hub-force harmonics ``D_N`` at N/rev (real stacked, 6): fixed, in-plane and vertical."""
    F = np.array([1.0 + 0.3j, 0.5 - 0.8j, 0.7 + 0.2j])
    return np.concatenate([F.real, -F.imag])  # phasor F = d_c - j d_s


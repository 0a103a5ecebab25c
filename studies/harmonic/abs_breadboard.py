"""Model of the single-plane active balancing system (ABS) breadboard, thesis Ch. 6.

Rotor spinning at constant ``Omega`` about ``e_3``; three balancing masses in the rotor
``xz`` plane: ``m_1`` moves along ``x`` (``n_1 = e_1``) at height ``z_1``; ``m_2, m_3``
move along ``z`` (``n_{2,3} = e_3``) at ``x_2 = -x_3``. The dynamometer measures the
force along ``a_1`` and the torque about ``a_2`` in the base frame (Section 6.5.1).

Pieces (one function per equation):

* :func:`c_abs`, :func:`d_abs` - eqs. (6.49)-(6.50) written as eqs. (6.34), (6.52)-(6.53);
* :func:`rotating_frame_z` - eq. (6.19), and :func:`z_breadboard` (the two measured rows);
* :func:`actuator`, :func:`sensor` - critically damped 2nd-order, unit DC gain;
* :func:`ltp_matrices` - the LTP model eqs. (6.38)-(6.39) as functions of time;
* :func:`ltp_coefficients` - its Fourier coefficients (only harmonics 0, +-1 are non-zero);
* :func:`t_and_w` - the T- and W-matrices of eqs. (6.45), (6.47) from the truncated HTM;
* :func:`sizing_margin` - the balancing capability check of eqs. (6.55)-(6.56).

Units: kg, m, s, N, N m, rad. ``d = [Delta S_1, Delta J_13]`` (kg m, kg m^2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import block_diag

from studies.harmonic.core import Array
from studies.harmonic.htf import htm, t_from_htm

G_EARTH = 9.81  # m/s^2


@dataclass(frozen=True)
class AbsParams:
    """ABS breadboard parameters (thesis Section 6.5.2 unless noted).

    Attributes
    ----------
    Omega_rpm : rotor speed [rpm] (7.8, Section 6.5.1).
    m : balancing masses ``(m_1, m_2, m_3)`` [kg] (4.6, 8.1, 8.1).
    z_1 : height of the x-moving mass [m] (0.98).
    x_2, x_3 : radial positions of the z-moving masses [m] (0.87, -0.87).
    stroke : half stroke ``s_bar = -s_underbar`` [m] (0.5).
    omega_a : actuator natural frequency [rad/s] (not in the thesis: our choice, 1.0).
    omega_s : load-sensor natural frequency [rad/s] (not in the thesis: our choice, 20.0).
    """

    Omega_rpm: float = 7.8
    m: tuple[float, float, float] = (4.6, 8.1, 8.1)
    z_1: float = 0.98
    x_2: float = 0.87
    x_3: float = -0.87
    stroke: float = 0.5
    omega_a: float = 1.0
    omega_s: float = 20.0

    @property
    def Omega(self) -> float:
        """Rotor rate [rad/s]."""
        return self.Omega_rpm * 2 * np.pi / 60

    def with_(self, **changes: object) -> AbsParams:
        """Copy with some fields changed (values, not mutation)."""
        return replace(self, **changes)


def unbalance(masses: list[tuple[float, float, float]]) -> Array:
    """``d = [Delta S_1, Delta J_13]`` of unbalance masses ``(m^s, x^s, z^s)`` (below 6.50).

    ``Delta S_1 = sum m^s x^s``, ``Delta J_13 = -sum m^s x^s z^s``.
    """
    dS1 = sum(m * x for m, x, _ in masses)
    dJ13 = -sum(m * x * z for m, x, z in masses)
    return np.array([dS1, dJ13])


def c_abs(p: AbsParams) -> Array:
    """``C_abs = [C^1 C^2 C^3]`` (2 x 9): ``y_a = [s_i, s_i', s_i'']`` to loads, (6.52)-(6.53).

    Rows: rotating-frame force ``f^r_O1`` (6.49) and torque ``tau^r_O2`` (6.50). The thesis
    prints ``[0 0 1]`` as the force row of ``C^2``; masses 2, 3 move along ``e_3`` and by
    eq. (6.49) give no in-plane force, so that row is zero here.
    """
    W2 = p.Omega**2
    m1, m2, m3 = p.m
    C1 = m1 * np.array([[-W2, 0.0, 1.0], [-W2 * p.z_1, 0.0, p.z_1]])  # eq. (6.52)
    C2 = -m2 * np.array([[0.0, 0.0, 0.0], [W2 * p.x_2, 0.0, p.x_2]])
    C3 = -m3 * np.array([[0.0, 0.0, 0.0], [W2 * p.x_3, 0.0, p.x_3]])  # eq. (6.53)
    return np.hstack([C1, C2, C3])


def d_abs(p: AbsParams) -> Array:
    """``D_abs`` of eq. (6.53): loads per unit ``[Delta S_1, Delta J_13]``."""
    W2 = p.Omega**2
    return np.array([[-W2, 0.0], [0.0, W2]])


def static_gain(p: AbsParams) -> Array:
    """Steady-state rotating-frame loads per unit mass position, ``C_abs`` at ``s' = s'' = 0``."""
    return c_abs(p)[:, 0::3]


def rotating_frame_z(theta: float) -> Array:
    """``Z(t)`` of eq. (6.19): rotor-frame in-plane loads to base frame."""
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s], [s, c]])
    return block_diag(R, R)


def z_breadboard(theta: float) -> Array:
    """Rows/columns of eq. (6.19) for ``f_O1`` and ``tau_O2`` with ``f^r_2 = tau^r_1 = 0``.

    ``f^a_1 = c f^r_1`` and ``tau^a_2 = c tau^r_2``, i.e. ``Z = cos(theta) I_2`` (Section 6.5.1).
    """
    Zf = rotating_frame_z(theta)
    return Zf[np.ix_([0, 3], [0, 3])]


def second_order(omega_n: float) -> tuple[Array, Array, Array, Array]:
    """Critically damped 2nd-order system with unit DC gain, states ``[q, q']``.

    ``q'' = -omega_n^2 q - 2 omega_n q' + omega_n^2 u``; outputs ``[q, q', q'']``.
    """
    A = np.array([[0.0, 1.0], [-omega_n**2, -2.0 * omega_n]])
    B = np.array([[0.0], [omega_n**2]])
    C = np.vstack([np.eye(2), A[1]])
    D = np.array([[0.0], [0.0], [omega_n**2]])
    return A, B, C, D


def actuator(p: AbsParams) -> tuple[Array, Array, Array, Array]:
    """``(A_a, B_a, C_a, D_a)`` of eq. (6.35): three actuators, outputs ``[s, s', s'']`` each."""
    A, B, C, D = second_order(p.omega_a)
    return (block_diag(A, A, A), block_diag(B, B, B), block_diag(C, C, C),
            block_diag(D, D, D))


def sensor(p: AbsParams) -> tuple[Array, Array, Array]:
    """``(A_s, B_s, C_s)`` of eqs. (6.36)-(6.37): two load channels (force, torque)."""
    A, B, C, _ = second_order(p.omega_s)
    C = C[:1]
    return block_diag(A, A), block_diag(B, B), block_diag(C, C)


def ltp_matrices(p: AbsParams, t: float) -> tuple[Array, Array, Array, Array]:
    """``A(t), B_u(t), B_d(t), C`` of the LTP model, eqs. (6.38)-(6.39)."""
    A_a, B_a, C_a, D_a = actuator(p)
    A_s, B_s, C_s = sensor(p)
    Z = z_breadboard(p.Omega * t)
    Cab = c_abs(p)
    A = np.block([[A_a, np.zeros((6, 4))], [B_s @ Z @ Cab @ C_a, A_s]])  # eq. (6.39)
    B_u = np.vstack([B_a, B_s @ Z @ Cab @ D_a])
    B_d = np.vstack([np.zeros((6, 2)), B_s @ Z @ d_abs(p)])
    C = np.hstack([np.zeros((2, 6)), C_s])  # eq. (6.38)
    return A, B_u, B_d, C


def ltp_coefficients(p: AbsParams) -> tuple[dict, dict, dict, dict]:
    """Fourier coefficients of eq. (6.39); ``Z(t) = cos(Omega t) I`` so ``Z_{+-1} = I/2``.

    Returns mappings harmonic -> matrix for ``A, B_u, B_d, C`` (eqs. 5.19, 5.26).
    """
    A_a, B_a, C_a, D_a = actuator(p)
    A_s, B_s, C_s = sensor(p)
    Cab, Dab = c_abs(p), d_abs(p)
    Z1 = 0.5 * np.eye(2)  # eq. (5.26) with Z_1c = I, Z_1s = 0
    A1 = np.block([[np.zeros((6, 6)), np.zeros((6, 4))], [B_s @ Z1 @ Cab @ C_a,
                                                          np.zeros((4, 4))]])
    A0 = block_diag(A_a, A_s)
    Bu0 = np.vstack([B_a, np.zeros((4, 3))])
    Bu1 = np.vstack([np.zeros((6, 3)), B_s @ Z1 @ Cab @ D_a])
    Bd1 = np.vstack([np.zeros((6, 2)), B_s @ Z1 @ Dab])
    C0 = np.hstack([np.zeros((2, 6)), C_s])
    A = {0: A0.astype(complex), 1: A1.astype(complex), -1: A1.astype(complex)}
    Bu = {0: Bu0.astype(complex), 1: Bu1.astype(complex), -1: Bu1.astype(complex)}
    Bd = {0: np.zeros((10, 2), complex), 1: Bd1.astype(complex), -1: Bd1.astype(complex)}
    return A, Bu, Bd, {0: C0.astype(complex)}


def t_and_w(p: AbsParams, order: int = 1) -> tuple[Array, Array]:
    """T- and W-matrices, eqs. (6.45) and (6.47), from the HTM truncated at ``order``.

    ``order = 1`` is the 3x3 block truncation of eq. (6.54). Rows are
    ``[f_c, tau_c, f_s, tau_s]`` (base-frame cosine then sine coefficients at ``Omega``);
    ``Y_1 = T u + W d`` (eq. 6.46).
    """
    A, Bu, Bd, C = ltp_coefficients(p)
    Du = {0: np.zeros((2, 3), complex)}
    Dd = {0: np.zeros((2, 2), complex)}
    Gu = htm(A, Bu, C, Du, p.Omega, order)  # eq. (6.41)
    Gd = htm(A, Bd, C, Dd, p.Omega, order)
    T = t_from_htm(Gu, order, 2, 3, n_out=1, n_in=0)  # eq. (6.45)
    W = t_from_htm(Gd, order, 2, 2, n_out=1, n_in=0)  # eq. (6.47)
    return T, W


def sizing_map(p: AbsParams) -> Array:
    """Matrix of eqs. (6.55)-(6.56): ``[-Delta S_1, Delta J_13] = M s`` at balance."""
    m1, m2, m3 = p.m
    return np.array([[m1, 0.0, 0.0], [m1 * p.z_1, m2 * p.x_2, m3 * p.x_3]])  # eq. (6.55)


def sizing_margin(p: AbsParams, dS1_bar: float = 2.2, dJ13_bar: float = 4.5
                  ) -> tuple[float, list[tuple[Array, float]]]:
    """How far the rectangle ``Omega_Delta`` sits inside the feasible set (Fig. 6.4).

    The image of the stroke box ``|s_i| <= stroke`` under :func:`sizing_map` is a zonotope
    (a parallelogram here, since columns 2 and 3 are parallel). Returns ``lambda - 1``,
    where ``lambda`` is the largest scaling of the rectangle that still fits (``> 0.05``
    means the 5% margin of Section 6.5.2), and ``(normal, lambda_facet)`` per facet.
    """
    M = sizing_map(p)
    gens = [M[:, i] * p.stroke for i in range(M.shape[1]) if np.linalg.norm(M[:, i]) > 0]
    facets = []
    for g in gens:
        n = np.array([-g[1], g[0]]) / np.linalg.norm(g)
        h_zono = sum(abs(n @ gi) for gi in gens)  # support function of the zonotope
        h_rect = abs(n[0]) * dS1_bar + abs(n[1]) * dJ13_bar  # rectangle in (-dS1, dJ13)
        facets.append((n, float(h_zono / h_rect)))
    lam = min(f[1] for f in facets)
    return lam - 1.0, facets

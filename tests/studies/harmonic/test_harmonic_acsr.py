"""Ch. 7 stand-in: LFR T-matrices, decoupling projector, HC compensator, qualitative findings."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from studies.harmonic import acsr, core

P = acsr.AcsrParams()


def test_lfr_t_matrix_equals_closed_loop_frequency_response():
    """Eq. (7.10) from the LFR blocks equals the state-space model closed with the MVA."""
    T_u, T_d, T_b = acsr.t_matrices(P)
    A, B_d, B_u, C_y, D_yd, D_yu = acsr.helicopter_with_mva(P)
    w = P.omega_N
    G_u = acsr.freq_resp((A, B_u, C_y, D_yu), w)
    G_d = acsr.freq_resp((A, B_d, C_y, D_yd), w)
    assert_allclose(T_u, core.t_matrix(G_u), atol=1e-10)
    assert_allclose(T_d, core.t_matrix(G_d), atol=1e-10)
    assert_allclose(T_b, core.t_matrix(acsr.lfr_blocks(P)["P22"]), atol=1e-12)


def test_pi_is_orthogonal_projector_onto_null_space_of_coupling():
    T_u, _, T_b = acsr.t_matrices(P)
    Pi, r = acsr.decoupling_projector(T_u, T_b)
    assert r == 4  # rank-2 complex MVA (two in-plane absorbers)
    assert_allclose(Pi @ Pi, Pi, atol=1e-12)
    assert_allclose(Pi, Pi.T, atol=1e-12)
    assert_allclose((T_u - T_b) @ Pi, 0, atol=1e-10 * np.abs(T_u - T_b).max())
    # the null space is the whole of it: rank(Pi) = 2m - r
    assert round(np.trace(Pi)) == 8 - r
    # Remark 37: T_u Pi = T_u_bar Pi; and Pi removes the in-plane hub response to u
    assert_allclose(T_u @ Pi, T_b @ Pi, atol=1e-10)
    S = core.t_matrix(acsr.lfr_blocks(P)["P12"][:2])  # in-plane rows of P_12
    assert_allclose(S @ Pi, 0, atol=1e-10 * np.abs(S).max())


def test_hc_compensator_equals_modulated_integrator():
    """The LTI form of (7.30)-(7.31) and the LTP form (7.20)-(7.24) give the same u(t)."""
    rng = np.random.default_rng(3)
    p, m, w, Dt = 2, 1, 5.0, 0.7
    K = core.t_matrix(rng.standard_normal((m, p)) + 1j * rng.standard_normal((m, p)))
    A_c, B_c, C_c = acsr.hc_compensator(K, w, Dt)
    a = rng.standard_normal((3, p))

    def y(t):
        return a[0] + a[1] * np.cos(1.3 * t) + a[2] * np.sin(4.0 * t)

    def f_ltp(t, Y):
        return np.concatenate([np.cos(w * t) * y(t), np.sin(w * t) * y(t)])

    def f_lti(t, z):
        return A_c @ z + B_c @ y(t)

    h, n = 1e-3, 3000
    Y, z = np.zeros(2 * p), np.zeros(2 * p)
    for k in range(n):  # RK4 on both
        t = k * h
        for f, name in ((f_ltp, "Y"), (f_lti, "z")):
            x = Y if name == "Y" else z
            k1 = f(t, x)
            k2 = f(t + h / 2, x + h / 2 * k1)
            k3 = f(t + h / 2, x + h / 2 * k2)
            k4 = f(t + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if name == "Y":
                Y = x
            else:
                z = x
    t = n * h
    u_ltp = 2 / Dt * np.kron([np.cos(w * t), np.sin(w * t)], np.eye(m)) @ K @ Y
    assert_allclose(C_c @ z, u_ltp, atol=1e-8)


def test_qualitative_findings_of_chapter_7():
    """HC destabilises the MVA below some Dt, D-HC does not; D-HC attenuates less; PD-HC
    moves from HC (w2 = 0) towards D-HC as w2 grows."""
    T_u, T_d, T_b = acsr.t_matrices(P)
    Pi, _ = acsr.decoupling_projector(T_u, T_b)
    D = acsr.disturbance(P)
    dts = np.geomspace(5.0, 0.1, 40)
    re_hc = acsr.track_mva_eigs(P, acsr.gain("HC", T_u, Pi, w=1e-2), dts).real.max(1)
    re_d = acsr.track_mva_eigs(P, acsr.gain("D-HC", T_u, Pi, w=1e-2), dts).real.max(1)
    assert re_hc[0] < 0 and re_hc[-1] > 0
    assert np.all(re_d < 0)
    a_hc = acsr.steady_state(acsr.gain("HC", T_u, Pi, w=0.0), T_u, T_d, D, Pi)["attenuation"]
    a_d = acsr.steady_state(acsr.gain("D-HC", T_u, Pi, w=0.0), T_u, T_d, D, Pi)["attenuation"]
    assert a_hc > a_d > 0
    a_pd = [acsr.steady_state(acsr.gain("PD-HC", T_u, Pi, w2=x), T_u, T_d, D, Pi)
            for x in (0.0, 1e3, 1e7)]
    assert_allclose(a_pd[0]["attenuation"], a_hc, rtol=1e-9)
    assert_allclose(a_pd[-1]["attenuation"], a_d, atol=1e-3)
    assert a_pd[-1]["U_par"] < a_pd[1]["U_par"] < a_pd[0]["U_par"]

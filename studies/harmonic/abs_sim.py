"""Time-domain simulation of the ABS breadboard under LQ-HC (thesis Sections 6.5.3-6.5.4).

The "truth" is simulated in the time domain, independently of the HTM used for design:

* actuators: exact closed-form response of the critically damped 2nd-order actuators to a
  position command held over each update interval (eq. 6.35);
* rotating-frame loads ``w = C_abs y_a + D_abs d`` (eq. 6.34), to base frame by ``Z(t)``
  (eq. 6.19), plus the residual of the removed exogenous force (Section 6.5.4);
* load sensors: critically damped 2nd-order filters, discretised with a first-order hold
  and run with ``scipy.signal.lfilter`` (state carried across intervals);
* harmonic analysis of the measured signals over the last ``n_avg`` revolutions of each
  interval (eqs. 5.8-5.9) and the LQ-HC update of eq. (6.48).

:func:`run_case` is a pure function of a frozen :class:`AbsCase` (Monte Carlo as a map).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import cont2discrete, lfilter

from studies.harmonic import abs_breadboard as ab
from studies.harmonic.analysis import harmonic_coefficients, signed_amplitude
from studies.harmonic.core import (
    Array,
    hc_update,
    lq_gain,
    robustness_bound,
    robustness_rho,
    submultiplicative_bound,
)

NOMINAL_UNBALANCE = ((6.0, 0.75, 1.46), (4.0, -0.75, 0.02))  # Section 6.5.4 (m, x, z)
THRESHOLDS = (0.07, 0.2)  # |f_O1| [N], |tau_O2| [N m], Section 6.5.3
A_E, PHI_E = 0.21, 1.93  # removed exogenous force f_e1 = A_e sin(Omega t + phi_e), 6.5.4


@dataclass(frozen=True)
class AbsCase:
    """One simulated balancing run.

    Attributes
    ----------
    plant : true ABS parameters (simulated).
    design : ABS parameters the controller believes (T-matrix of eq. 6.45 built on these).
    unbalance_masses : true unbalance masses ``(m^s, x^s, z^s)``.
    f_res : (amplitude [N], phase [rad]) of the residual exogenous force left after the
        compensation of Section 6.5.4, ``f_res(t) = a sin(Omega t + phi)`` (base frame).
    alpha : ``Q = alpha I_4``; ``R = I_3`` (Section 6.5.3).
    n_updates : number of HC updates (iterations ``0..n_updates``).
    update_time : ``Delta t`` [s] (200 s; 26 revolutions at 7.8 rpm).
    n_avg : revolutions analysed at the end of each interval.
    samples_per_rev : time step = period / samples_per_rev.
    record : keep the measured signals (every 20th sample) in the result.
    """

    plant: ab.AbsParams = field(default_factory=ab.AbsParams)
    design: ab.AbsParams = field(default_factory=ab.AbsParams)
    unbalance_masses: tuple[tuple[float, float, float], ...] = NOMINAL_UNBALANCE
    f_res: tuple[float, float] = (0.0, 0.0)
    alpha: float = 10.0
    n_updates: int = 4
    update_time: float = 200.0
    n_avg: int = 10
    samples_per_rev: int = 400
    record: bool = False


@dataclass(frozen=True)
class AbsResult:
    """Per-iteration record: ``Y[k]`` measured harmonics with masses at ``s_actual[k]``;
    ``s_computed[k]`` is the HC output to apply at ``k+1`` (Table 6.1 rows)."""

    Y: Array  # (n_it, 4) [f_c, tau_c, f_s, tau_s]
    s_actual: Array  # (n_it, 3)
    s_computed: Array  # (n_it, 3)
    saturated: bool
    t: Array | None = None  # record=True: sample times [s]
    y: Array | None = None  # record=True: measured (force, torque), base frame

    @property
    def loads(self) -> Array:
        """Signed amplitudes (force [N], torque [N m]) per iteration, shape (n_it, 2)."""
        return np.array([signed_amplitude(y) for y in self.Y])


def actuator_response(s0: Array, v0: Array, u: Array, omega: float, tau: Array
                      ) -> tuple[Array, Array, Array]:
    """Exact ``s, s', s''`` of ``s'' = -w^2 (s - u) - 2 w s'`` from ``(s0, v0)``, u constant.

    With ``e = s - u``: ``e(tau) = (c1 + c2 tau) e^{-w tau}``, ``c1 = e0``, ``c2 = v0 + w e0``.
    ``tau`` shape (n,), states shape (3,); returns three (n, 3) arrays.
    """
    c1 = s0 - u
    c2 = v0 + omega * c1
    ex = np.exp(-omega * tau)[:, None]
    tt = tau[:, None]
    s = u + (c1 + c2 * tt) * ex
    v = (v0 - omega * c2 * tt) * ex
    a = (omega**2 * c1 - 2 * omega * c2 + omega**2 * c2 * tt) * ex
    return s, v, a


def sensor_filter(omega_s: float, dt: float) -> tuple[Array, Array]:
    """FOH discretisation (exact for piecewise-linear input) of ``w^2 / (s + w)^2``."""
    num, den, _ = cont2discrete(([omega_s**2], [1.0, 2 * omega_s, omega_s**2]), dt,
                                method="foh")
    return np.ravel(num), np.ravel(den)


def run_case(case: AbsCase) -> AbsResult:
    """Simulate ``n_updates`` LQ-HC updates of eq. (6.48) on the breadboard; pure function."""
    P, Dsg = case.plant, case.design
    Omega = P.Omega
    period = 2 * np.pi / Omega
    n_rev = case.update_time / period
    if abs(n_rev - round(n_rev)) > 1e-6:
        raise ValueError(f"update_time = {case.update_time} s is {n_rev:.4f} revolutions; "
                         "must be an integer number")
    n_rev = round(n_rev)
    dt = period / case.samples_per_rev
    n_step = n_rev * case.samples_per_rev
    n_win = case.n_avg * case.samples_per_rev

    T_hat, _ = ab.t_and_w(Dsg)  # design model, eq. (6.45)
    K = lq_gain(T_hat, case.alpha * np.eye(4), np.eye(3))  # eqs. (5.43) / (6.48)
    Cab, Dab = ab.c_abs(P), ab.d_abs(P)
    d = ab.unbalance(list(case.unbalance_masses))
    b, a = sensor_filter(P.omega_s, dt)
    zi = [np.zeros(max(len(a), len(b)) - 1) for _ in range(2)]
    a_res, phi_res = case.f_res

    s0, v0 = np.zeros(3), np.zeros(3)
    u = np.zeros(3)
    Ys, s_act, s_cmp, t_rec, y_rec = [], [], [], [], []
    saturated = False
    tau = dt * np.arange(n_step)
    for k in range(case.n_updates + 1):
        t = k * case.update_time + tau
        s, v, acc = actuator_response(s0, v0, u, P.omega_a, tau)
        y_a = np.stack([s, v, acc], axis=2).reshape(n_step, 9)  # [s_i, s_i', s_i''] per mass
        w = y_a @ Cab.T + Dab @ d  # eq. (6.34), rotor frame
        meas = np.cos(Omega * t)[:, None] * w  # eq. (6.19), Z = cos(theta) I
        meas[:, 0] += a_res * np.sin(Omega * t + phi_res)
        y = np.empty_like(meas)
        for ch in range(2):
            y[:, ch], zi[ch] = lfilter(b, a, meas[:, ch], zi=zi[ch])
        Y = harmonic_coefficients(y[-n_win:], t[-n_win:], Omega)  # eqs. (5.8)-(5.9)
        u_next = hc_update(u, Y, T_hat, K)  # eq. (6.48): u + K_648 (T u - Y)
        if np.any(np.abs(u_next) > P.stroke):
            saturated = True
            u_next = np.clip(u_next, -P.stroke, P.stroke)
        Ys.append(Y)
        if case.record:
            t_rec.append(t[::20])
            y_rec.append(y[::20])
        s_act.append(u.copy())
        s_cmp.append(u_next)
        # state at the end of the interval (one more step of the exact response)
        sE, vE, _ = actuator_response(s0, v0, u, P.omega_a, np.array([n_step * dt]))
        s0, v0, u = sE[0], vE[0], u_next
    if case.record:
        return AbsResult(np.array(Ys), np.array(s_act), np.array(s_cmp), saturated,
                         np.concatenate(t_rec), np.concatenate(y_rec))
    return AbsResult(np.array(Ys), np.array(s_act), np.array(s_cmp), saturated)


def _draw(rng: np.random.Generator, bound: float, size: int | None, dist: str) -> Array:
    if dist == "uniform":
        return rng.uniform(-bound, bound, size)
    if dist == "normal3":  # "+-bound" read as 3 sigma
        return rng.normal(0.0, bound / 3.0, size)
    raise ValueError(f"dist = {dist!r}, expected 'uniform' or 'normal3'")


def sample_mc_case(rng: np.random.Generator, n_updates: int = 4,
                   dist: str = "uniform") -> AbsCase:
    """Draw one case with the uncertainties of Section 6.5.4.

    ``dist = "uniform"``: uniform on each +- range (the literal reading);
    ``"normal3"``: normal with the +- value as three standard deviations.

    * unbalance masses +-0.2 kg, their locations +-0.1 m;
    * compensated disturbance amplitude +-0.05 N, phase +-0.1 rad: the residual is
      ``A_e sin(. + phi_e) - (A_e + dA) sin(. + phi_e + dphi)``;
    * ABS components (as Section 6.5.3): balancing masses +-0.1 kg, locations +-0.05 m.
    """
    nom = ab.AbsParams()
    dm = _draw(rng, 0.1, 3, dist)
    dz1, dx2, dx3 = _draw(rng, 0.05, 3, dist)
    plant = nom.with_(m=tuple(float(x) for x in np.add(nom.m, dm)), z_1=nom.z_1 + dz1,
                      x_2=nom.x_2 + dx2, x_3=nom.x_3 + dx3)
    unb = tuple((float(m + _draw(rng, 0.2, None, dist)), float(x + _draw(rng, 0.1, None, dist)),
                 float(z + _draw(rng, 0.1, None, dist))) for m, x, z in NOMINAL_UNBALANCE)
    dA, dphi = _draw(rng, 0.05, None, dist), _draw(rng, 0.1, None, dist)
    ph_true = A_E * np.exp(1j * PHI_E)
    ph_comp = (A_E + dA) * np.exp(1j * (PHI_E + dphi))
    res = ph_true - ph_comp  # a sin(x + phi) is Im(a e^{j phi} e^{jx})
    return AbsCase(plant=plant, design=nom, unbalance_masses=unb,
                   f_res=(float(abs(res)), float(np.angle(res))), n_updates=n_updates)


def mc_seed_case(args: tuple[int, int, str]) -> AbsCase:
    """Case ``i`` of the study seeded with ``seed`` (independent streams per run)."""
    seed, i, dist = args
    return sample_mc_case(np.random.default_rng([seed, i]), dist=dist)


def mc_run(args: tuple[int, int, str]) -> tuple[Array, bool, Array]:
    """Picklable map item for ``learnfly.parallel.run_map``.

    Returns (|force|, |torque|) at the last iteration, whether a stroke limit was hit,
    and the true unbalance ``d`` of the run.
    """
    case = mc_seed_case(args)
    res = run_case(case)
    return np.abs(res.loads[-1]), res.saturated, ab.unbalance(list(case.unbalance_masses))


def robustness_chunk(args: tuple[int, int, int]) -> Array:
    """Robustness samples of Section 6.5.3 (map item): rows ``[rho, bound_5.55, bound_sub]``.

    ABS masses +-0.1 kg and locations (z_1, x_2, x_3) +-0.05 m, uniform; ``T_hat`` is the
    nominal T-matrix, ``T`` the perturbed one and ``Delta T = T_hat - T`` (eq. 5.51).
    """
    seed, start, n = args
    nom = ab.AbsParams()
    T_hat, _ = ab.t_and_w(nom)
    Q, R = 10.0 * np.eye(4), np.eye(3)
    out = np.empty((n, 3))
    for j in range(n):
        rng = np.random.default_rng([seed, start + j])
        dm = rng.uniform(-0.1, 0.1, 3)
        dz1, dx2, dx3 = rng.uniform(-0.05, 0.05, 3)
        pert = nom.with_(m=tuple(float(x) for x in np.add(nom.m, dm)), z_1=nom.z_1 + dz1,
                         x_2=nom.x_2 + dx2, x_3=nom.x_3 + dx3)
        T, _ = ab.t_and_w(pert)
        dT = T_hat - T
        out[j] = (robustness_rho(T_hat, dT, Q, R), robustness_bound(T, dT, Q, R),
                  submultiplicative_bound(T_hat, dT, Q, R))
    return out

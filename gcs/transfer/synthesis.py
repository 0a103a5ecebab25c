"""Robust fixed-structure H-infinity transfer map, thesis §10.2.2-10.2.3 (eq. 10.7, 10.10).

Problem (eq. 10.7 made robust over a finite family ``G_2^(k)``, k = 1..K, of target models)::

    min_theta  max_k || W (G_1 - G_2^(k) M_theta) ||_inf

with ``M_theta`` of fixed orders, unit constant terms, Hurwitz numerator and denominator
by construction (:mod:`.structure`).  python-control has no structured H-infinity tuner
(MATLAB ``systune``), so it is solved as the epigraph of a semi-infinite program on a
frequency grid ``w_i`` (log-spaced, plus w = 0)::

    min_{theta, tau}  tau   s.t.  |e_ik(theta)|^2 <= tau   for all (i, k),
    e_ik = W(j w_i) (G_1(j w_i) - G_2^(k)(j w_i) M_theta(j w_i)),

by a constraint-exchange method: SLSQP (smooth constraints, exact gradients from
:meth:`.MapStructure.response`) on an active subset of grid points, then the whole grid is
checked and its violating local maxima join the subset, until no grid point exceeds tau.
Several starts (a linear least-squares fit of the structure to G_1 / G_2^nom, perturbations
of it and random maps) guard against local minima.  The achieved norm of the best map is
then verified with ``control.norm(..., 'inf')`` per family member, and the peak frequencies
that the grid missed (``control.linfnorm``) are added to the grid and the problem re-solved.

Dead times enter the grid exactly (``e^{-j w tau}``); ``control.norm`` needs a rational model,
so there the delays are Padé approximants (``pade_order``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
from scipy.optimize import minimize

from .maps import TransferMap, map_tf, weighted_norm
from .plants import Plant, responses
from .structure import MapStructure

__all__ = ["SynthesisOptions", "TransferMap", "synthesize_map", "weighted_norm", "map_tf"]


@dataclass(frozen=True)
class SynthesisOptions:
    """Numerical settings of :func:`synthesize_map` (defaults used for every reported map).

    Attributes
    ----------
    w_min, w_max, n_grid : frequency grid, log-spaced [rad/s], plus w = 0.
    starts : number of starts (1 = the least-squares fit only); each is screened with a few
        short exchange rounds, the two best are solved to convergence.
    seed : seed of the random starts.
    max_rounds : constraint-exchange rounds per start.
    n_add : grid points added per round (largest violating local maxima).
    rtol : a grid point violates when ``|e|^2 > tau (1 + rtol)``.
    refine_rounds : grid refinements from the ``control.linfnorm`` peaks.
    pade_order : Padé order of the delays in the verification.
    theta_bounds : bounds of the log-coefficients of the factors.
    tiebreak : ``"none"`` (default, the min-max of eq. 10.7 only) or ``"l2"``: a second,
        lexicographic stage that picks, among the maps within ``tiebreak_slack`` of the min-max
        value, the one with the least mean |e|^2 over the grid points in ``tiebreak_band``
        [rad/s] (the min-max has a family of optimal maps; docs/reproduction.md, Ch. 10).
    tiebreak_slack : relative slack on the squared min-max value allowed to the second stage.
    """

    w_min: float = 1e-3
    w_max: float = 1e3
    n_grid: int = 400
    starts: int = 6
    seed: int = 0
    max_rounds: int = 30
    n_add: int = 40
    rtol: float = 1e-6
    refine_rounds: int = 3
    pade_order: int = 8
    theta_bounds: tuple[float, float] = (-14.0, 10.0)
    tiebreak: Literal["none", "l2"] = "none"
    tiebreak_slack: float = 1e-3
    tiebreak_band: tuple[float, float] = (0.1, 100.0)


def _peak_frequency(M, G1: Plant, G2: Plant, W, pade_order: int) -> float:
    sys = W * (G1.tf(pade_order) - G2.tf(pade_order) * map_tf(M))
    _, fpeak = control.linfnorm(sys)
    return float(fpeak)


def _local_max(E: np.ndarray) -> np.ndarray:
    """Mask of the local maxima of each row of ``E`` (end points included)."""
    pad = np.pad(E, ((0, 0), (1, 1)), constant_values=-np.inf)
    return (E >= pad[:, :-2]) & (E >= pad[:, 2:])


class _Problem:
    """Grid data of one synthesis: ``e = A - B M`` on the grid, for all K models."""

    def __init__(self, G1, targets, W, structure, w):
        self.structure = structure
        self.set_grid(G1, targets, W, w)

    def set_grid(self, G1, targets, W, w):
        self.w = np.asarray(w, dtype=float)
        self.s = 1j * self.w
        Wn, Wd = (np.asarray(c, dtype=float).ravel() for c in control.tfdata(W))
        Wj = np.polyval(Wn, self.s) / np.polyval(Wd, self.s)
        self.A = Wj * G1.freqresp(self.w)  # W G_1, (Nw,)
        self.B = Wj * responses(targets, self.w)  # W G_2^(k), (K, Nw)

    def err2(self, theta) -> np.ndarray:
        M = self.structure.response(theta, self.s)[0]
        return np.abs(self.A - self.B * M) ** 2

    def solve_subset(self, theta0, tau0, ks, iw, bounds, maxiter=200):
        """SLSQP epigraph on the points (ks, iw); tau scaled by tau0."""
        st, s, A, B = self.structure, self.s[iw], self.A[iw], self.B[ks, iw]
        p = st.n_params
        scale = max(tau0, 1e-300)

        def cons(x):
            M = st.response(x[:p], s)[0]
            return x[p] - np.abs(A - B * M) ** 2 / scale

        def cons_jac(x):
            M, dM = st.response(x[:p], s)
            e = A - B * M
            J = np.empty((s.size, p + 1))
            J[:, :p] = (-2.0 * np.real(np.conj(e) * (-B * dM))).T / scale  # d(tau - |e|^2)
            J[:, p] = 1.0
            return J

        x0 = np.append(theta0, 1.0)
        res = minimize(lambda x: x[p], x0, jac=lambda x: np.eye(p + 1)[p], method="SLSQP",
                       constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                       bounds=[bounds] * p + [(0.0, None)],
                       options={"maxiter": maxiter, "ftol": 1e-10})
        return np.clip(res.x[:p], *bounds)

    def exchange(self, theta0, opt: SynthesisOptions, rounds: int | None = None,
                 maxiter: int = 200):
        """Constraint-exchange solution from ``theta0``: (theta, grid max of |e|^2)."""
        theta = np.clip(np.asarray(theta0, dtype=float), *opt.theta_bounds)
        E = self.err2(theta)
        loc = _local_max(E)
        # initial subset: the two largest local maxima of every model whose peak is within a
        # factor 4 (in |e|^2) of the worst, and the 20 worst points
        cand = np.where(loc & (E >= 0.25 * E.max()), E, -np.inf)
        top = np.argsort(cand, axis=1)[:, -2:]
        active = {(k, i) for k in range(E.shape[0]) for i in top[k] if np.isfinite(cand[k, i])}
        active |= {tuple(divmod(int(j), E.shape[1])) for j in np.argsort(E, axis=None)[-20:]}
        best = (E.max(), theta)
        for _ in range(opt.max_rounds if rounds is None else rounds):
            ks, iw = (np.array(v) for v in zip(*sorted(active), strict=True))
            theta = self.solve_subset(theta, E.max(), ks, iw, opt.theta_bounds, maxiter)
            E = self.err2(theta)
            tau = E[ks, iw].max()
            if E.max() < best[0]:
                best = (E.max(), theta)
            viol = np.where(_local_max(E) & (E > tau * (1 + opt.rtol)), E, -np.inf)
            new = [tuple(divmod(int(j), E.shape[1])) for j in np.argsort(viol, axis=None)
                   [-opt.n_add:] if np.isfinite(viol.flat[j])]
            new = [n for n in new if n not in active]
            if not new:
                break
            active |= set(new)
        return best[1], float(best[0])


    def band_mean(self, theta, band) -> float:
        m = (self.w >= band[0]) & (self.w <= band[1])
        return float(self.err2(theta)[:, m].mean()) if m.any() else float("nan")

    def tiebreak(self, theta0, tau_star: float, opt: SynthesisOptions):
        """Second stage: min mean |e|^2 s.t. |e_ik|^2 <= tau* (1 + slack), by exchange."""
        st, p = self.structure, self.structure.n_params
        bound = tau_star * (1.0 + opt.tiebreak_slack)
        band = (self.w >= opt.tiebreak_band[0]) & (self.w <= opt.tiebreak_band[1])
        if not band.any():
            raise ValueError(f"tiebreak_band = {opt.tiebreak_band} holds no grid frequency")
        sb, Ab, Bb = self.s[band], self.A[band], self.B[:, band]
        E0 = max(float(self.err2(theta0)[:, band].mean()), 1e-300)

        def obj(th):
            M, dM = st.response(th, sb)
            e = Ab - Bb * M
            g = -2.0 * np.real((np.conj(e) * Bb).sum(axis=0) @ dM.T) / e.size
            return float(np.mean(np.abs(e) ** 2)) / E0, g / E0

        theta = np.asarray(theta0, dtype=float)
        E = self.err2(theta)
        active = {tuple(divmod(int(j), E.shape[1]))
                  for j in np.flatnonzero((_local_max(E) & (E > 0.5 * bound)).ravel())}
        active |= {tuple(divmod(int(j), E.shape[1])) for j in np.argsort(E, axis=None)[-20:]}
        for _ in range(opt.max_rounds):
            ks, iw = (np.array(v) for v in zip(*sorted(active), strict=True))
            s, A, B = self.s[iw], self.A[iw], self.B[ks, iw]

            def cons(x, s=s, A=A, B=B):
                return 1.0 - np.abs(A - B * st.response(x, s)[0]) ** 2 / bound

            def cons_jac(x, s=s, A=A, B=B):
                M, dM = st.response(x, s)
                return (2.0 * np.real(np.conj(A - B * M) * (-B * dM))).T / bound

            res = minimize(obj, theta, jac=True, method="SLSQP",
                           constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                           bounds=[opt.theta_bounds] * p, options={"maxiter": 300, "ftol": 1e-12})
            cand = np.clip(res.x, *opt.theta_bounds)
            E = self.err2(cand)
            viol = np.where(_local_max(E) & (E > bound * (1 + opt.rtol)), E, -np.inf)
            new = [tuple(divmod(int(j), E.shape[1])) for j in np.argsort(viol, axis=None)
                   [-opt.n_add:] if np.isfinite(viol.flat[j])]
            new = [n for n in new if n not in active]
            if not new:
                theta = cand
                break
            active |= set(new)
        if self.err2(theta).max() > bound * (1 + opt.rtol):  # no feasible second stage
            return np.asarray(theta0, dtype=float)
        return theta


def _ls_start(G1: Plant, G2: Plant, W, st: MapStructure, w: np.ndarray) -> np.ndarray:
    """Linear least-squares (Levy) fit of the structure to G_1 / G_2, mirrored to Hurwitz."""
    wp = w[w > 0]
    s = 1j * wp
    Mi = G1.freqresp(wp) / G2.freqresp(wp)
    K0 = abs(G1.dcgain() / G2.dcgain()) if st.free_gain else 1.0
    Mi = Mi / K0
    Wn, Wd = (np.asarray(c, dtype=float).ravel() for c in control.tfdata(W))
    # e = W G_2 (M_i - N/D): weight the linear residual N - M_i D by |W G_2| / |D|, with
    # |D| ~ 1 + |s|^n (Levy's bias, roughly undone)
    wt = np.abs(np.polyval(Wn, s) / np.polyval(Wd, s) * G2.freqresp(wp))
    wt = wt / (1.0 + np.abs(s) ** st.n_den)
    cols = [s**i for i in range(1, st.n_num + 1)] + [-Mi * s**i for i in range(1, st.n_den + 1)]
    Areal = np.array(cols).T * wt[:, None]
    rhs = (Mi - 1.0) * wt
    X = np.linalg.lstsq(np.vstack([Areal.real, Areal.imag]), np.concatenate([rhs.real, rhs.imag]),
                        rcond=None)[0]
    num = np.concatenate([X[:st.n_num][::-1], [1.0]])
    den = np.concatenate([X[st.n_num:][::-1], [1.0]])
    num[0] = num[0] if abs(num[0]) > 1e-6 else 1e-6
    den[0] = den[0] if abs(den[0]) > 1e-6 else 1e-6
    return st.params(K0 * num, den, mirror=True)


def synthesize_map(G1: Plant, targets: Sequence[Plant], W: control.TransferFunction,
                   structure: MapStructure, *, nominal: Plant | None = None,
                   options: SynthesisOptions = SynthesisOptions(),
                   x0: tuple[Sequence[float], Sequence[float]] | None = None) -> TransferMap:
    """Robust fixed-structure transfer map minimising eq. (10.7) over ``targets``.

    Parameters
    ----------
    G1 : Plant
        Source model (eq. 10.8, 10.12).
    targets : sequence of Plant
        Target models: one (nominal map) or a sampled/gridded uncertain family.
    W : control.TransferFunction
        Performance weight (:func:`.makeweight`).
    structure : MapStructure
        Orders of M (eq. 10.10: ``MapStructure(2, 2)``).
    nominal : Plant, optional
        Nominal target model, used for the least-squares start (default ``targets[0]``;
        pass it for uncertain families, whose first members are box corners).
    x0 : (num, den), optional
        Extra starting map (any polynomials; mirrored to Hurwitz).

    Returns
    -------
    TransferMap
        With the verified worst-case norm.
    """
    targets = tuple(targets)
    if not targets:
        raise ValueError("synthesize_map: targets is empty")
    opt = options
    st = structure
    w = np.concatenate([[0.0], np.logspace(np.log10(opt.w_min), np.log10(opt.w_max), opt.n_grid)])
    prob = _Problem(G1, targets, W, st, w)
    rng = np.random.default_rng(opt.seed)
    theta_ls = _ls_start(G1, nominal or targets[0], W, st, w)
    starts = [theta_ls]
    if x0 is not None:
        starts.append(st.params(*x0, mirror=True))
    while len(starts) < opt.starts:
        if len(starts) % 2:
            starts.append(theta_ls + rng.normal(0.0, 1.0, st.n_params))
        else:
            starts.append(rng.normal(0.0, 1.5, st.n_params))
    # multi-start: screen every start cheaply, then polish the two best
    screen = [prob.exchange(t0, opt, rounds=3, maxiter=40)
              for t0 in starts[:max(opt.starts, 1 + (x0 is not None))]]
    screen.sort(key=lambda r: r[1])
    sols = [prob.exchange(th, opt) for th, _ in screen[:2]]
    theta, tau_star = min(sols, key=lambda r: r[1])
    if opt.tiebreak == "l2":
        theta = prob.tiebreak(theta, tau_star, opt)
    elif opt.tiebreak != "none":
        raise ValueError(f"SynthesisOptions.tiebreak = {opt.tiebreak!r}, must be 'l2' or 'none'")
    pade = f"Padé order {opt.pade_order} in control.norm; exact e^(-jw tau) on the grid"
    has_delay = G1.delay > 0 or any(G.delay > 0 for G in targets)
    for _ in range(opt.refine_rounds + 1):
        num, den = st.polys(theta)
        grid_max = float(np.sqrt(prob.err2(theta).max()))
        norms = weighted_norm((num, den), G1, targets, W, opt.pade_order)
        k = int(np.argmax(norms))
        if norms[k] <= grid_max * (1 + 1e-3):
            break
        # the grid missed a peak: add the peak frequencies of the models above the grid max
        extra = [_peak_frequency((num, den), G1, targets[j], W, opt.pade_order)
                 for j in np.flatnonzero(norms > grid_max * (1 + 1e-4))]
        extra = [f for f in extra if np.isfinite(f) and f > 0]
        if not extra:
            break
        w = np.unique(np.concatenate([w, extra, np.array(extra) * 0.999, np.array(extra) * 1.001]))
        prob.set_grid(G1, targets, W, w)
        theta, tau_star = prob.exchange(theta, opt)
        if opt.tiebreak == "l2":
            theta = prob.tiebreak(theta, tau_star, opt)
    num, den = st.polys(theta)
    return TransferMap(num, den, st, float(norms.max()), grid_max, k, len(targets),
                       float(np.sqrt(tau_star)), prob.band_mean(theta, opt.tiebreak_band),
                       pade if has_delay else "none", theta)

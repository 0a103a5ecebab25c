"""Table 4.1 under every reading the thesis text supports, with spreads over J1(t) draws.

Usage::

    python -m studies.table_4_1_variants                 # 4 named + 6 drawn J1, ~4 min
    python -m studies.table_4_1_variants --draws 0 1 2 3 4 5 --json runs/t41.json

The §4.5.2 parameters are all printed (k = 100, Gamma = 1000 I6, lambda = 10, sigma = 10,
omega(0), theta_hat(0), omega_d = s(t)[1 1 1]); what the text leaves open is:

* **J1(t)** -- "a sinusoidal mass displacement profile ... of an articulated appendage"
  (§4.5, no numbers). Named profiles of ``spacecraft.VARIANTS`` plus seeded draws of the
  same family (:func:`drawn_profile`): the seed spread of this table is over J1 draws.
* **where the leakage sits** -- "Controller C ... includes the sigma modification in the
  update law (4.23)" with (4.23) theta_hat' = Gamma W e:  ``"3.46"`` adds -sigma theta_hat
  outside Gamma as eq. (3.46) prints it (gamma e x^2 - sigma theta_hat);  ``"gamma"`` puts
  it inside, Gamma (W^T e - sigma theta_hat) (leakage sigma*gamma = 1e4 1/s).
* **the norm window** -- t >= 1 s (``studies.table_4_1``'s default) or the whole [0, T].

Every reading is run; none is chosen by its distance to the thesis numbers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from learnfly.parallel import run_map
from studies.congelation.metrics import error_norms
from studies.congelation.spacecraft import (
    VARIANTS,
    Appendage,
    InertiaProfile,
    TrackingController,
    simulate,
)
from studies.output import write_json
from studies.table_4_1 import OMEGA0_TRACK, THESIS_4_1

#: C_gamma: leakage inside Gamma; P: no adaptation (Gamma = 0, theta_hat = 0), the
#: reference that shows what the leakage reduces Controller C to.
CONTROLLERS = ("A", "B", "C", "C_gamma", "P")
DEFAULT_PROFILE = "baseline"


def drawn_profile(seed: int) -> InertiaProfile:
    """One J1(t) of the appendage family spanned by the named profiles (seeded).

    m ~ U[2, 10] kg, rho0 = U[0.5, 1.5] m along a random direction, n_hat random unit,
    a ~ U[0.2, 1.0] m, Omega ~ U[0.5, 2.0] rad/s (slow ... heavy of ``VARIANTS``).
    """
    rng = np.random.default_rng([41, seed])
    d = rng.normal(size=3)
    n = rng.normal(size=3)
    rho0 = rng.uniform(0.5, 1.5) * d / np.linalg.norm(d)
    return InertiaProfile(appendage=Appendage(
        m=float(rng.uniform(2.0, 10.0)), rho0=tuple(float(x) for x in rho0),
        n_hat=tuple(float(x) for x in n / np.linalg.norm(n)),
        a=float(rng.uniform(0.2, 1.0)), Omega=float(rng.uniform(0.5, 2.0))))


def profile(name: str) -> InertiaProfile:
    """A named profile of ``VARIANTS`` or ``draw<seed>``."""
    return VARIANTS[name] if name in VARIANTS else drawn_profile(int(name.removeprefix("draw")))


def controller(v: str, inr: InertiaProfile) -> TrackingController:
    """Controller ``v`` of :data:`CONTROLLERS` with the §4.5.2 parameters."""
    if v == "C_gamma":  # Gamma (W^T e - sigma theta_hat): the code computes
        # Gamma (W^T e - (sigma'/gamma) theta_hat), so sigma' = sigma * gamma
        return TrackingController(variant="C", sigma=10.0 * 1000.0,
                                  Delta_J_max=inr.Delta_J_max, J_dot_max=inr.J_dot_max)
    if v == "P":  # u = -k e only: Gamma = 0 keeps theta_hat = 0
        return TrackingController(variant="B", gamma=0.0)
    return TrackingController(variant=v, Delta_J_max=inr.Delta_J_max,
                              J_dot_max=inr.J_dot_max)


def run_one(item: tuple[str, str, float, float, float]) -> dict:
    """Map item ``(profile, controller, horizon, rtol, t_skip)`` -> norms on both windows."""
    name, v, horizon, rtol, t_skip = item
    inr = profile(name)
    # C_gamma's leakage (sigma gamma = 1e4 1/s) makes the system stiff: RK45 needs ~60x the
    # steps of LSODA for the same result (5 s: ||e||_2 agrees to 4e-6 relative)
    method = "LSODA" if v == "C_gamma" else "RK45"
    r = simulate(inr, controller(v, inr), horizon, OMEGA0_TRACK, rtol=rtol, atol=rtol * 1e-2,
                 method=method)
    keep = r.t >= t_skip - 1e-9
    skip, full = error_norms(r.t[keep], r.e[keep]), error_norms(r.t, r.e)
    return {"profile": name, "controller": v, "sigma_Jdot": inr.sigma,
            "skip": [skip.l2_samples, skip.linf], "full": [full.l2_samples, full.linf],
            "theta_final": float(np.linalg.norm(r.xi[-1]))}


def orderings(norms: dict[str, list[float]], c: str) -> dict[str, bool]:
    """Thesis orderings with ``c`` as Controller C: A < C < B on both norms."""
    a, b, cc = norms["A"], norms["B"], norms[c]
    return {"l2_A<C<B": a[0] < cc[0] < b[0], "linf_A<C<B": a[1] < cc[1] < b[1]}


def spread(x: list[float]) -> dict[str, float]:
    v = np.asarray(x, float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0}


def study(profiles: list[str], horizon: float, rtol: float, t_skip: float,
          workers: int) -> dict:
    """All (profile, controller) runs; orderings per reading; spreads over the draws."""
    items = [(p, v, horizon, rtol, t_skip) for p in profiles for v in CONTROLLERS]
    rows = run_map(run_one, items, workers=workers)
    by: dict[str, dict[str, dict]] = {}
    for r in rows:
        by.setdefault(r["profile"], {})[r["controller"]] = r
    readings = {f"{c}/{w}": (c, w) for c in ("C", "C_gamma") for w in ("skip", "full")}
    out: dict = {"thesis": THESIS_4_1, "t_skip": t_skip, "horizon": horizon, "profiles": {},
                 "readings": {}}
    for p, runs in by.items():
        out["profiles"][p] = {
            "sigma_Jdot": runs["A"]["sigma_Jdot"],
            "norms": {w: {v: runs[v][w] for v in CONTROLLERS} for w in ("skip", "full")},
            "theta_final": {v: runs[v]["theta_final"] for v in CONTROLLERS},
            "orderings": {k: orderings({v: runs[v][w] for v in CONTROLLERS}, c)
                          for k, (c, w) in readings.items()}}
    draws = [p for p in by if p.startswith("draw")]
    for k, (c, w) in readings.items():
        rr = {"reproduced_in": [p for p in by if all(out["profiles"][p]["orderings"][k]
                                                     .values())]}
        if draws:
            rr["draw_spread"] = {v: {"l2": spread([by[p][v][w][0] for p in draws]),
                                     "linf": spread([by[p][v][w][1] for p in draws])}
                                 for v in ("A", "B", c)}
        out["readings"][k] = rr
    return out


def format_report(res: dict) -> str:
    th = res["thesis"]
    lines = [f"Table 4.1 readings (horizon {res['horizon']:g} s; 'skip' = t >= "
             f"{res['t_skip']:g} s, 'full' = [0, T]); ||e||_2 | ||e||_inf, A / B / C",
             f"  {'thesis':22s} {th['A'][0]:.2f} / {th['B'][0]:.2f} / {th['C'][0]:.2f}"
             f"  |  {th['A'][1]:.2f} / {th['B'][1]:.2f} / {th['C'][1]:.2f}"]
    for k, rr in res["readings"].items():
        c, w = k.split("/")
        lines.append(f"reading C = {c}, window {w}: A<C<B on both norms in "
                     f"{len(rr['reproduced_in'])}/{len(res['profiles'])} profiles "
                     f"{rr['reproduced_in']}")
        d = res["profiles"].get(DEFAULT_PROFILE)
        if d:
            n = d["norms"][w]
            lines.append(f"  {'default (' + DEFAULT_PROFILE + ')':22s} "
                         f"{n['A'][0]:.2f} / {n['B'][0]:.2f} / {n[c][0]:.2f}  |  "
                         f"{n['A'][1]:.3f} / {n['B'][1]:.3f} / {n[c][1]:.3f}")
        if "draw_spread" in rr:
            s = rr["draw_spread"]
            lines.append(f"  {'draws mean +- std':22s} " + " / ".join(
                f"{s[v]['l2']['mean']:.2f}+-{s[v]['l2']['std']:.2f}" for v in ("A", "B", c))
                + "  |  " + " / ".join(
                f"{s[v]['linf']['mean']:.3f}+-{s[v]['linf']['std']:.3f}" for v in ("A", "B", c)))
    lines.append("per profile (skip window, ||e||_2): A / B / C / C_gamma / P(no adaptation), "
                 "sigma = max|dJ/dt|")
    for p, d in res["profiles"].items():
        n = d["norms"]["skip"]
        lines.append(f"  {p:10s} sigma {d['sigma_Jdot']:6.1f}  " + " / ".join(
            f"{n[v][0]:.2f}" for v in CONTROLLERS) + "   |theta_hat(T)| " + " / ".join(
            f"{d['theta_final'][v]:.1f}" for v in CONTROLLERS))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--draws", type=int, nargs="*", default=list(range(6)),
                   help="seeds of drawn J1(t) profiles (0-5)")
    p.add_argument("--named", nargs="*", default=list(VARIANTS),
                   help=f"named profiles ({' '.join(VARIANTS)})")
    p.add_argument("--horizon", type=float, default=100.0, help="tracking time [s] (100)")
    p.add_argument("--t-skip", type=float, default=1.0, help="start of the 'skip' window (1)")
    p.add_argument("--rtol", type=float, default=1e-6, help="solver rtol (1e-6)")
    p.add_argument("--workers", type=int, default=2, help="processes (2)")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    a = p.parse_args(argv)
    bad = [n for n in a.named if n not in VARIANTS]
    if bad:
        p.error(f"--named: unknown profile {bad[0]!r}; allowed: {', '.join(VARIANTS)}")
    profiles = [*a.named, *(f"draw{s}" for s in a.draws)]
    res = study(profiles, a.horizon, a.rtol, a.t_skip, a.workers)
    print(format_report(res))
    write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())

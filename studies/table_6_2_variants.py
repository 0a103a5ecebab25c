"""Table 6.2 under the readings the text of §6.5.4 supports, with spreads over master seeds.

Usage::

    python -m studies.table_6_2_variants                         # 6 seeds x 500 runs x 5
    python -m studies.table_6_2_variants --runs 100 --seeds 62 0 --json runs/t62.json

Readings of "A Monte Carlo study (500 simulations) has been carried out with respect to:
uncertainty on the unbalancing masses (+-0.2 kg) and on their locations (+-0.1 m);[3]
uncertainty on the amplitude (+-0.05 N) and phase (+-0.1 rad) of the compensated
disturbance force; uncertainty on the ABS components" (§6.5.4):

* ``d-uniform`` / ``d-normal3`` -- the unbalance draws change the true unbalance d of the
  plant; +- read as uniform bounds or as 3 sigma (``studies.table_6_2``'s two columns);
* ``fn3-uniform`` / ``fn3-normal3`` -- footnote 3: "The values of the unbalancing masses are
  used only for the computation of the gravity torque (6.51)". Read literally, the
  unbalance uncertainty is an error of the gravity-torque removal (Remark 33), not of the
  plant: the true d stays nominal. The simulation removes gravity exactly (as the default
  study does), so in this reading only the disturbance and ABS draws remain;
* ``no-dist-error`` -- an ablation, not a reading: d-uniform with the disturbance removal
  exact, to show the floor the disturbance error sets on the mean force.

The draws of one (seed, run) are the same stream in every reading (same rng order).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from learnfly.parallel import add_executor_args, executor_from_args, run_map
from studies.harmonic import abs_sim
from studies.output import write_json
from studies.table_6_2 import THESIS

READINGS = ("d-uniform", "d-normal3", "fn3-uniform", "fn3-normal3", "no-dist-error")
DEFAULT_SEED = 62


def case(seed: int, i: int, reading: str) -> abs_sim.AbsCase:
    """Case ``i`` of master ``seed`` under ``reading`` (one of :data:`READINGS`)."""
    dist = "normal3" if reading.endswith("normal3") else "uniform"
    c = abs_sim.sample_mc_case(np.random.default_rng([seed, i]), dist=dist)
    if reading.startswith("fn3"):  # footnote 3: the plant keeps the nominal unbalance
        c = abs_sim.AbsCase(plant=c.plant, design=c.design, f_res=c.f_res,
                            n_updates=c.n_updates)
    elif reading == "no-dist-error":
        c = abs_sim.AbsCase(plant=c.plant, design=c.design,
                            unbalance_masses=c.unbalance_masses, n_updates=c.n_updates)
    return c


def run_one(item: tuple[int, int, str]) -> tuple[float, float, bool, float]:
    """Map item ``(seed, i, reading)`` -> |force|, |torque| at the last iteration, stroke hit,
    and the quadrature (sin) part of the residual disturbance [N]."""
    seed, i, reading = item
    c = case(seed, i, reading)
    r = abs_sim.run_case(c)
    f, t = np.abs(r.loads[-1])
    return float(f), float(t), bool(r.saturated), float(abs(c.f_res[0] * np.cos(c.f_res[1])))


def quadrature_floor(dist: str, n: int = 200_000) -> float:
    """E|sin part| of the disturbance-removal error [N] (the part masses moving on rotor
    axes cannot cancel: they act through cos(Omega t) only, eq. 6.19 with Z = cos I)."""
    rng = np.random.default_rng(0)
    dA = abs_sim._draw(rng, 0.05, n, dist)
    dphi = abs_sim._draw(rng, 0.1, n, dist)
    res = abs_sim.A_E * np.exp(1j * abs_sim.PHI_E) - (abs_sim.A_E + dA) * np.exp(
        1j * (abs_sim.PHI_E + dphi))
    return float(np.mean(np.abs(res.real)))  # a sin(x + phi): sin coefficient a cos(phi)


def stats(rows: list[tuple[float, float, bool, float]]) -> dict:
    """Table 6.2 statistics of one (reading, seed)."""
    a = np.array([r[:2] for r in rows])
    f_thr, t_thr = abs_sim.THRESHOLDS
    return {"Mean": a.mean(0).tolist(), "Standard Deviation": a.std(0).tolist(),
            "Minimum": a.min(0).tolist(), "Maximum": a.max(0).tolist(),
            "below": int(((a[:, 0] < f_thr) & (a[:, 1] < t_thr)).sum()), "runs": len(rows),
            "stroke_hit": int(sum(r[2] for r in rows)),
            "quadrature_mean": float(np.mean([r[3] for r in rows]))}


def study(readings: list[str], seeds: list[int], runs: int, workers: int,
          executor: object = None) -> dict:
    """``{reading: {"per_seed": {seed: stats}, "spread": {...}}}``."""
    items = [(s, i, rd) for rd in readings for s in seeds for i in range(runs)]
    out_rows = run_map(run_one, items, workers=workers, executor=executor, chunksize=10)
    res: dict = {"thesis": THESIS, "thresholds": abs_sim.THRESHOLDS, "runs": runs,
                 "seeds": seeds, "quadrature_floor": {d: quadrature_floor(d)
                                                      for d in ("uniform", "normal3")},
                 "readings": {}}
    k = 0
    for rd in readings:
        per = {}
        for s in seeds:
            per[s] = stats(out_rows[k:k + runs])
            k += runs
        spread = {}
        for key in ("Mean", "Standard Deviation", "Minimum", "Maximum"):
            v = np.array([per[s][key] for s in seeds])
            spread[key] = {"mean": v.mean(0).tolist(),
                           "std": (v.std(0, ddof=1) if len(seeds) > 1 else 0 * v[0]).tolist()}
        b = np.array([per[s]["below"] for s in seeds], float)
        spread["below"] = {"mean": float(b.mean()), "std": float(b.std(ddof=1))
                           if len(seeds) > 1 else 0.0, "min": int(b.min())}
        res["readings"][rd] = {"per_seed": per, "spread": spread}
    return res


def format_report(res: dict) -> str:
    seeds, n = res["seeds"], res["runs"]
    d = DEFAULT_SEED if DEFAULT_SEED in seeds else seeds[0]
    lines = [f"Table 6.2 readings: {n} runs per seed, seeds {seeds}; |force| [N] / |torque| "
             f"[Nm] at the last iteration; default seed {d}, spread = mean +- std over seeds"]
    for rd, r in res["readings"].items():
        p, s = r["per_seed"][d], r["spread"]
        lines.append(f"{rd}: below thresholds {p['below']}/{n} at seed {d}, "
                     f"{s['below']['mean']:.1f} +- {s['below']['std']:.1f} over seeds "
                     f"(min {s['below']['min']}); stroke hit {p['stroke_hit']}; thesis: all")
        for key, th in res["thesis"].items():
            lines.append(f"  {key:20s} seed {d}: {p[key][0]:.4f} / {p[key][1]:.4f}   seeds: "
                         f"{s[key]['mean'][0]:.4f}+-{s[key]['std'][0]:.4f} / "
                         f"{s[key]['mean'][1]:.4f}+-{s[key]['std'][1]:.4f}   thesis "
                         f"{th[0]:.3f} / {th[1]:.3f}")
    q = res["quadrature_floor"]
    lines.append(f"E|quadrature part of the disturbance-removal error| (cannot be balanced): "
                 f"{q['uniform']:.4f} N uniform, {q['normal3']:.4f} N normal3 "
                 f"(thesis mean force 0.003 N)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=500, help="runs per seed (500)")
    p.add_argument("--seeds", type=int, nargs="+", default=[62, 0, 1, 2, 3, 4],
                   help="master seeds (62 = the default study's, then 0-4)")
    p.add_argument("--readings", nargs="+", default=list(READINGS), choices=READINGS,
                   metavar="READING", help=f"subset of {', '.join(READINGS)}")
    add_executor_args(p, workers=2)
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    a = p.parse_args(argv)
    if a.runs < 1:
        p.error(f"--runs = {a.runs}: must be >= 1")
    with executor_from_args(a) as ex:
        res = study(a.readings, a.seeds, a.runs, a.workers, ex)
    print(format_report(res))
    write_json(a.json, res)
    return 0


if __name__ == "__main__":
    # run the importable copy: a Dask cluster unpickles the tasks by module name
    # (studies.table_6_2_variants), which a worker can import and `__main__` it cannot
    from studies.table_6_2_variants import main as _main

    sys.exit(_main())

"""Tables 2.1 and 2.2 over seeds (thesis §2.4-2.5): the documented stair, seed spreads.

Usage::

    python -m studies.table_2_seeds                     # seeds 0-5, step 0.05 m, both tables
    python -m studies.table_2_seeds --seeds 0 1 2 3 4 5 6 7 --table 2.1 --json out.json

Flies the cases of :mod:`studies.table_2_1` (antx ch2: hedging gamma_H = 300, standard
gamma_M = 100 and 300) and :mod:`studies.table_2_2` (antx_2dof rig: hedging and standard
gamma = 100, standard 300) on the documented stair (step ``--step``, 0.05 m) once per seed
(sensor noise on), and prints peak / RMS of e^P (eq. 2.25) or e^x (eq. 2.28) as
mean +- std and min-max over the seeds, beside the default seed (1) and the thesis.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from learnfly.parallel import run_map
from studies.output import write_json
from studies.table_2_1 import THESIS_2_1, cases_2_1, run_stair
from studies.table_2_2 import THESIS_2_2, cases_2_2

DEFAULT_SEED = 1  # the seed the single-seed tables in docs/adaptive.md use


def spread(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max())}


def study(table: str, step: float, seeds: list[int], workers: int) -> dict[str, dict]:
    """``{case name: {"peak": spread, "rms": spread, "per_seed": ..., "thesis": ...}}``."""
    make, thesis = (cases_2_1, THESIS_2_1) if table == "2.1" else (cases_2_2, THESIS_2_2)
    cases = [c for s in seeds for c in make([step], seed=s)]
    res = run_map(run_stair, cases, workers=workers)
    out: dict[str, dict] = {}
    for c, r in zip(cases, res, strict=True):
        row = out.setdefault(c.name, {"seeds": [], "peak_per_seed": [], "rms_per_seed": [],
                                      "thesis": thesis.get(c.thesis or "")})
        row["seeds"].append(c.seed)
        row["peak_per_seed"].append(r.peak)
        row["rms_per_seed"].append(r.rms)
    for row in out.values():
        row["peak"] = spread(row["peak_per_seed"])
        row["rms"] = spread(row["rms_per_seed"])
    return out


def format_table(table: str, rows: dict[str, dict]) -> str:
    lines = [f"Table {table}: peak / RMS [m] over seeds {next(iter(rows.values()))['seeds']}",
             f"{'case':<24}{'peak mean+-std':>18}{'[min, max]':>18}{'seed 1':>8}"
             f"{'RMS mean+-std':>18}{'seed 1':>8}{'thesis':>17}"]
    for name, r in rows.items():
        d = (r["seeds"].index(DEFAULT_SEED) if DEFAULT_SEED in r["seeds"] else None)
        s1p = f"{r['peak_per_seed'][d]:.4f}" if d is not None else "-"
        s1r = f"{r['rms_per_seed'][d]:.4f}" if d is not None else "-"
        th = r["thesis"]
        th_s = f"{th[0]:.4f} / {th[1]:.4f}" if th and all(map(math.isfinite, th)) else "-"
        p, q = r["peak"], r["rms"]
        lines.append(f"{name:<24}{p['mean']:>9.4f} +- {p['std']:.4f}"
                     f"   [{p['min']:.3f}, {p['max']:.3f}]{s1p:>8}"
                     f"{q['mean']:>9.4f} +- {q['std']:.4f}{s1r:>8}{th_s:>17}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(6)), help="seeds (0-5)")
    p.add_argument("--step", type=float, default=0.05, help="stair step a [m] (0.05)")
    p.add_argument("--table", choices=("2.1", "2.2", "both"), default="both")
    p.add_argument("--workers", type=int, default=1, help="parallel runs (1)")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    a = p.parse_args(argv)
    tables = ("2.1", "2.2") if a.table == "both" else (a.table,)
    out = {}
    for t in tables:
        out[t] = study(t, a.step, a.seeds, a.workers)
        print(format_table(t, out[t]), flush=True)
    write_json(a.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

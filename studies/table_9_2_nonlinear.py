"""Table 9.2 in flight: S-ILC vs K-ILC over uncertain ANT-X vehicles, nonlinear and batched.

The nonlinear counterpart of :mod:`studies.table_9_2` (the linear plant of eq. 9.10): the
eight-shape mission of §9.4 (``missions/eight_antx_silc.yaml`` and
``missions/eight_antx_kilc.yaml``: Table 9.1's parameters, t_ILC = 0.05 s) learnt with the
nominal model of eq. (9.12) on simulated ANT-X vehicles whose physical parameters are
uncertain: for an uncertainty p (5, 10, 20, 40 %) the mass, each principal inertia and
the motor thrust constant k_f are the vehicle file's times 1 + p u, u uniform on [-1, 1]
and drawn independently per parameter (Table 9.2's uniform "+-p" reading). The PX4
parameters stay nominal, there is no wind and the mocap noise is the arena's (0.5 mm).

Every vehicle flies both algorithms with the same seed (a paired comparison), on the
batched tracking-only runner (:mod:`gcs.batch_runner`: each vehicle starts hovering at the
trajectory start; no take-off, FCC, MAVLink or mocap transport; e_pos of eq. 9.11 on the
truth plus mocap noise). "First iteration" is j = 1 (as Table 9.2), "steady state" the mean
of j = ``--steady-from`` .. the last trial. Statistics: mean +- std over the vehicles of
all seeds; the seed spread is the range of the per-seed means. A vehicle whose flight
diverges or whose learnt table leaves the arena is counted as lost, not averaged.

Run ``python -m studies.table_9_2_nonlinear`` (defaults: 4 levels x 12 vehicles x 2 seeds x
8 trials; about a minute on two cores), ``--plants 50 --seeds 0 1 2 3`` for more.
One (level, algorithm, seed) batch is one map item: ``--workers`` / ``--scheduler`` as the
other studies (each batch already uses every core of its machine).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from learnfly.parallel import add_executor_args, executor_from_args, run_map
from studies.output import write_json

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = {"S-ILC": ROOT / "missions" / "eight_antx_silc.yaml",
            "K-ILC": ROOT / "missions" / "eight_antx_kilc.yaml"}
#: the linear study (``python -m studies.table_9_2 --uncertainty 5 10 20 40``, seed 0, 100
#: plants x 10 repeats, docs/learning.md): level -> alg -> ((first mean, std), (steady...))
#: of ||E_j||_2 on eq. (9.10)
LINEAR = {
    5: {"S-ILC": ((1.061, 0.217), (0.2640, 0.0028)), "K-ILC": ((1.171, 0.278), (0.2638, 0.0029))},
    10: {"S-ILC": ((1.459, 0.497), (0.2643, 0.0056)), "K-ILC": ((1.515, 0.548), (0.2641, 0.0056))},
    20: {"S-ILC": ((2.307, 0.974), (0.2640, 0.0107)), "K-ILC": ((2.270, 0.946), (0.2638, 0.0108))},
    40: {"S-ILC": ((4.130, 1.978), (0.2716, 0.0233)), "K-ILC": ((4.051, 1.887), (0.2714, 0.0236))},
}


@dataclass(frozen=True)
class Task:
    """One map item: the vehicles of one level and seed, flying one algorithm."""

    level: int  # %
    algorithm: str  # S-ILC | K-ILC
    seed: int
    plants: int
    trials: int


def draw_body(seed: int, level: int, plant: int) -> dict:
    """Factors on mass, the three principal inertias and k_f: 1 + p u, u ~ U[-1, 1]."""
    u = np.random.default_rng([seed, level, plant]).uniform(-1.0, 1.0, 5)
    f = 1.0 + level / 100.0 * u
    return {"mass": float(f[0]), "inertia": tuple(float(x) for x in f[1:4]),
            "k_f": float(f[4])}


def fly(task: Task) -> dict:
    """e_pos [m] (plants, trials) of one batch (NaN after a vehicle is lost)."""
    from gcs.batch_runner import Member, fly_batch
    from gcs.mission import load_mission

    w0, c0 = time.perf_counter(), time.process_time()
    m = load_mission(MISSIONS[task.algorithm])
    m = replace(m, learning=replace(m.learning, iterations=task.trials))
    members = [Member(10_000 * task.seed + 100 * task.level + p,
                      draw_body(task.seed, task.level, p)) for p in range(task.plants)]
    runs = fly_batch(m, members, task.trials)
    e = np.full((task.plants, task.trials), np.nan)  # NaN: not flown (lost before)
    for k, r in enumerate(runs):
        e[k, :len(r.result.e_pos)] = r.result.e_pos
    lost = [(k, len(r.result.e_pos), r.status) for k, r in enumerate(runs) if r.status != "ok"]
    return {"task": task, "e_pos": e, "status": [r.status for r in runs], "lost": lost,
            "wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0,
            "vehicle_seconds": float(sum(r.sim_seconds for r in runs))}


def summarize(results: list[dict], steady_from: int) -> list[dict]:
    """Per level and algorithm: E_0, first (j = 1) and steady state, mean +- std over the
    vehicles; the seed spread of the means; the paired K - S difference at j = 1."""
    rows = []
    levels = sorted({r["task"].level for r in results})
    for lv in levels:
        row: dict = {"level": lv}
        by = {a: [r for r in results if r["task"].level == lv and r["task"].algorithm == a]
              for a in MISSIONS}
        for a, rs in by.items():
            rs = sorted(rs, key=lambda r: r["task"].seed)
            e = np.concatenate([r["e_pos"] for r in rs])
            ok = np.all(np.isfinite(e), axis=1)
            first, steady = e[ok, 1], e[ok, steady_from:].mean(axis=1)
            kept = [r["e_pos"][np.all(np.isfinite(r["e_pos"]), axis=1)] for r in rs]
            per_seed = [(k[:, 1].mean(), k[:, steady_from:].mean()) for k in kept if len(k)]
            row[a] = {"E0": float(e[ok, 0].mean()), "n": int(ok.sum()), "lost": int((~ok).sum()),
                      "first": (float(first.mean()), float(first.std(ddof=1))),
                      "steady": (float(steady.mean()), float(steady.std(ddof=1))),
                      "first_seeds": (float(min(p[0] for p in per_seed)),
                                      float(max(p[0] for p in per_seed))),
                      "steady_seeds": (float(min(p[1] for p in per_seed)),
                                       float(max(p[1] for p in per_seed))),
                      "e_mean": [float(x) for x in np.nanmean(e[ok], axis=0)]}
        es = np.concatenate([r["e_pos"] for r in sorted(by["S-ILC"], key=lambda r: r["task"].seed)])
        ek = np.concatenate([r["e_pos"] for r in sorted(by["K-ILC"], key=lambda r: r["task"].seed)])
        both = np.all(np.isfinite(es), axis=1) & np.all(np.isfinite(ek), axis=1)
        d = ek[both, 1] - es[both, 1]
        dss = ek[both, steady_from:].mean(axis=1) - es[both, steady_from:].mean(axis=1)
        row["paired"] = {"first_K_minus_S": (float(d.mean()), float(d.std(ddof=1))),
                         "first_S_better_frac": float(np.mean(d > 0)),
                         "steady_K_minus_S": (float(dss.mean()), float(dss.std(ddof=1)))}
        rows.append(row)
    return rows


def print_table(rows: list[dict], steady_from: int, trials: int) -> None:
    print(f"e_pos [cm] (eq. 9.11): mean +- std over vehicles [seed spread of the mean]; "
          f"first = j = 1, steady = mean of j = {steady_from}..{trials - 1}")
    print("linear = studies.table_9_2 on eq. (9.10), ||E_j||_2 (another plant and metric: "
          "compare the trends)")
    print(f"{'level':>5} {'alg':6} {'n':>3} {'lost':>4} {'E_0':>6} | {'first (j=1)':>14} "
          f"{'[seeds]':>13} {'linear':>14} | {'steady':>13} {'[seeds]':>13} {'linear':>16}")
    for s in rows:
        for a in MISSIONS:
            c, lin = s[a], LINEAR.get(s["level"], {}).get(a)
            (fm, fs), (sm, sd) = c["first"], c["steady"]
            lf = f"{lin[0][0]:.3f} +- {lin[0][1]:.3f}" if lin else "-"
            ls = f"{lin[1][0]:.4f} +- {lin[1][1]:.4f}" if lin else "-"
            f0, f1 = c["first_seeds"]
            s0, s1 = c["steady_seeds"]
            print(f"{s['level']:>4}% {a:6} {c['n']:>3} {c['lost']:>4} {100 * c['E0']:6.2f} | "
                  f"{100 * fm:5.2f} +- {100 * fs:5.2f} [{100 * f0:5.2f}-{100 * f1:5.2f}] "
                  f"{lf:>14} | {100 * sm:4.2f} +- {100 * sd:4.2f} "
                  f"[{100 * s0:5.2f}-{100 * s1:5.2f}] {ls:>16}")
    print("\nPaired (same vehicle, same seed): K - S [cm]")
    for s in rows:
        p = s["paired"]
        (d, dsd), (q, qsd) = p["first_K_minus_S"], p["steady_K_minus_S"]
        print(f"{s['level']:>4}%: first {100 * d:+6.2f} +- {100 * dsd:5.2f} (S better on "
              f"{100 * p['first_S_better_frac']:3.0f}% of vehicles); steady {100 * q:+6.2f} +- "
              f"{100 * qsd:5.2f}")
    print("\nmean e_pos per trial [cm]:")
    for s in rows:
        for a in MISSIONS:
            print(f"{s['level']:>4}% {a:6} " + " ".join(f"{100 * x:6.2f}" for x in s[a]["e_mean"]))


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uncertainty", type=int, nargs="+", default=[5, 10, 20, 40],
                    help="levels in %% (1..60)")
    ap.add_argument("--plants", type=int, default=12, help="vehicles per level and seed")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                    help="master seeds (vehicle draws and noise); their spread is printed")
    ap.add_argument("--trials", type=int, default=8, help="learning trials j = 0..T-1 (>= 3)")
    ap.add_argument("--steady-from", type=int, default=None,
                    help="first trial of the steady state (default: the last half, >= 2)")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    add_executor_args(ap, workers=1)
    args = ap.parse_args(argv)
    if args.plants < 2:
        ap.error(f"--plants = {args.plants}, must be >= 2 (a std over vehicles)")
    if args.trials < 3:
        ap.error(f"--trials = {args.trials}, must be >= 3 (j = 0, first j = 1, a steady state)")
    if any(not 1 <= lv <= 60 for lv in args.uncertainty):
        ap.error(f"--uncertainty {args.uncertainty}: each level must be 1..60 %")
    steady_from = args.steady_from if args.steady_from is not None else \
        max(2, args.trials // 2)
    if not 2 <= steady_from < args.trials:
        ap.error(f"--steady-from = {steady_from}, must be 2..{args.trials - 1}")
    tasks = [Task(lv, a, s, args.plants, args.trials) for lv in args.uncertainty
             for a in MISSIONS for s in args.seeds]
    t0, c0 = time.perf_counter(), time.process_time()
    print(f"table_9_2_nonlinear: {len(tasks)} batches of {args.plants} ANT-X vehicles x "
          f"{args.trials} trials (levels {args.uncertainty} %, seeds {args.seeds})",
          file=sys.stderr)
    with executor_from_args(args) as ex:
        results = run_map(_fly_and_say, [(t, t0) for t in tasks], workers=args.workers,
                          executor=ex)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rows = summarize(results, steady_from)
    vs = sum(r["vehicle_seconds"] for r in results)
    print(f"{args.plants} vehicles x {len(args.seeds)} seeds per level, {args.trials} trials, "
          f"uniform +-p on mass, inertia (per axis), k_f; batched tracking-only runner; "
          f"wall {wall:.1f} s (CPU here {cpu:.1f} s), {vs:.0f} vehicle-seconds\n")
    print_table(rows, steady_from, args.trials)
    for r in results:
        t = r["task"]
        for k, flown, why in r.get("lost", []):
            b = draw_body(t.seed, t.level, k)
            print(f"lost: {t.level}% seed {t.seed} vehicle {k} (mass x{b['mass']:.2f}, inertia "
                  f"x({', '.join(f'{x:.2f}' for x in b['inertia'])}), k_f x{b['k_f']:.2f}), "
                  f"{t.algorithm} after {flown} trials: {why}")
    write_json(args.json, {"rows": rows, "wall_s": wall, "cpu_s": cpu, "trials": args.trials,
                           "plants": args.plants, "seeds": args.seeds,
                           "steady_from": steady_from})
    return rows


def _fly_and_say(item: tuple[Task, float]) -> dict:
    task, t0 = item
    r = fly(task)
    lost = sum(s != "ok" for s in r["status"])
    print(f"  {task.level:>2}% {task.algorithm} seed {task.seed}: {task.plants} vehicles flown"
          f" ({lost} lost) in {r['wall_s']:.1f} s", file=sys.stderr, flush=True)
    return r


if __name__ == "__main__":
    # run the importable copy: a Dask cluster unpickles the tasks by module name
    from studies.table_9_2_nonlinear import main as _main

    _main()

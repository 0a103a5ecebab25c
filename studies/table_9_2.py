"""Reproduce thesis Tables 9.2 and 9.3: S-ILC vs K-ILC Monte Carlo on eq. (9.10).

Setting (§9.3, Table 9.1): nominal plant G(s) = w_n^2 / (s^2 + 2 xi w_n s + w_n^2), w_n = 1.8
rad/s, xi = 0.8; the true plants draw w_n and xi with an uncertainty p (5, 10, 20, 40 %);
output disturbance d(t) = 0.5 sin^2(t), output noise of standard deviation 0.01,
y_d(t) = sin(0.5 pi t), t_ILC = 0.01 s, 30 iterations (trials j = 0..30), 100 plants x 10
repeats; the learning always uses the nominal model.

Open choices (defaults, each switchable with ``--variant``, see ``VARIANTS``):

* uncertainty: uniform on +-p (``ureal``/``usample`` reading, Table 9.3's "+-"); ``gauss``
  draws N(0, p) instead (the text's "standard deviation");
* trial length 4 s (one period of y_d) -> N = 400; ``T2``/``T8`` use 2 s / 8 s;
* first input U_0 = Y_d (the serial ILC commands the reference first); ``U0zero``: U_0 = 0;
* "first iteration" = trial j = 1 (after one update); steady state = mean of j = 20..30;
* S-ILC smoother: textbook RTS (``printed``: Algorithm 3 as printed), prior mean
  d_f0 = 0 (``d0first``: the first residual), P(0) is the prior of the first sample
  (``P0Q``: of the sample before it);
* noise sigma = 0.01 (``noisevar``: reads N(0, 0.01) as a variance, sigma = 0.1);
* table statistics: mean +- std over the 100 per-plant means (each the mean of 10 repeats).

Run ``python -m studies.table_9_2`` (Table 9.2), ``--uncertainty 10 20 40`` (Table 9.3),
``--variant all --plants 30 --repeats 3`` (sensitivity to every open choice).
"""

from __future__ import annotations

import os

# one BLAS thread per worker process: the Monte Carlo is parallel over plants (run_map)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import functools
import json
import time
from dataclasses import asdict, dataclass, replace

import control  # noqa: E402
import numpy as np  # noqa: E402

from gcs.learning import KalmanILC, SILCParams, SmootherILC, lift_continuous, steady_state
from learnfly.parallel import add_executor_args, executor_from_args, run_map

WN, XI = 1.8, 0.8  # eq. (9.10) nominal
THESIS = {  # level % -> alg -> ((first mean, std), (steady mean, std)); Tables 9.2, 9.3
    5: {"S-ILC": ((0.84, 0.10), (0.23, 0.01)), "K-ILC": ((1.46, 0.21), (0.23, 0.01))},
    10: {"S-ILC": ((1.30, 0.32), (0.23, 0.01)), "K-ILC": ((1.99, 0.42), (0.23, 0.01))},
    20: {"S-ILC": ((2.39, 0.65), (0.23, 0.01)), "K-ILC": ((2.74, 0.66), (0.23, 0.01))},
    40: {"S-ILC": ((4.33, 2.53), (0.38, 0.25)), "K-ILC": ((4.10, 2.16), (0.28, 0.18))},
}


@dataclass(frozen=True)
class StudyConfig:
    """Every setting of one Monte Carlo (defaults: the choices stated in the module doc)."""

    t_ilc: float = 0.01
    trial_s: float = 4.0
    iterations: int = 30
    noise_std: float = 0.01
    sampling: str = "uniform"  # or "gauss"
    u0: str = "yd"  # or "zero"
    form: str = "textbook"  # or "printed"
    d0: str = "zero"  # or "first_residual"
    first_prior: str = "P0"  # or "P0+Q"


VARIANTS: dict[str, dict] = {
    "default": {},
    "gauss": {"sampling": "gauss"},
    "T2": {"trial_s": 2.0},
    "T8": {"trial_s": 8.0},
    "U0zero": {"u0": "zero"},
    "printed": {"form": "printed"},
    "d0first": {"d0": "first_residual"},
    "P0Q": {"first_prior": "P0+Q"},
    "noisevar": {"noise_std": 0.1},
}


def plant_tf(wn: float, xi: float) -> control.TransferFunction:
    """eq. (9.10)."""
    return control.tf([wn**2], [1.0, 2.0 * xi * wn, wn**2])


@functools.lru_cache(maxsize=8)
def _learners(cfg: StudyConfig):
    N = round(cfg.trial_s / cfg.t_ilc)
    nominal = lift_continuous(plant_tf(WN, XI), cfg.t_ilc, N)
    sp = SILCParams(d0=cfg.d0, form=cfg.form, first_prior=cfg.first_prior)  # Table 9.1
    return nominal, SmootherILC(nominal, sp), KalmanILC(nominal)


def draw_plant(rng: np.random.Generator, level: float, sampling: str) -> tuple[float, float]:
    """True (w_n, xi) with relative uncertainty ``level`` (0.05 for 5 %)."""
    if sampling == "uniform":
        a, b = rng.uniform(-1.0, 1.0, 2)
    elif sampling == "gauss":
        a, b = rng.standard_normal(2)
    else:
        raise ValueError(f"sampling = {sampling!r}, must be 'uniform' or 'gauss'")
    return WN * (1.0 + level * a), XI * (1.0 + level * b)


def run_plant(task: tuple[StudyConfig, float, int, int, int]) -> dict:
    """One plant, ``repeats`` learning cycles of both algorithms on common noise.

    Returns ||E_j||_2 for j = 0..iterations, arrays of shape (repeats, iterations + 1).
    """
    cfg, level, plant, repeats, seed = task
    ss = np.random.SeedSequence([seed, round(level * 1000), plant])
    plant_ss, *noise_ss = ss.spawn(1 + repeats)
    wn, xi = draw_plant(np.random.default_rng(plant_ss), level, cfg.sampling)
    nominal, silc, kilc = _learners(cfg)
    N = nominal.n_samples
    F_true = lift_continuous(plant_tf(wn, xi), cfg.t_ilc, N, shift=nominal.shift).F_axis(0)
    t = nominal.output_times()  # y(1..N)
    Y_d = np.sin(0.5 * np.pi * t)
    D = 0.5 * np.sin(t) ** 2
    U_first = Y_d.copy() if cfg.u0 == "yd" else np.zeros(N)
    out = {"S-ILC": np.empty((repeats, cfg.iterations + 1)),
           "K-ILC": np.empty((repeats, cfg.iterations + 1)), "wn": wn, "xi": xi}
    for r in range(repeats):
        noise = cfg.noise_std * np.random.default_rng(noise_ss[r]).standard_normal(
            (cfg.iterations + 1, N))
        kilc.reset()
        for name, ilc in (("S-ILC", silc), ("K-ILC", kilc)):
            U = U_first
            for j in range(cfg.iterations + 1):
                Y = F_true @ U + D + noise[j]  # the true plant, lifted exactly (ZOH)
                out[name][r, j] = np.linalg.norm(Y_d - Y)
                if j < cfg.iterations:
                    U = ilc.update(U, Y, Y_d).U_next
    return out


def run_study(cfg: StudyConfig, level_pct: int, plants: int, repeats: int, seed: int = 0,
              workers: int | None = None, executor=None) -> dict:
    """Monte Carlo for one uncertainty level; per-plant means and the table statistics."""
    tasks = [(cfg, level_pct / 100.0, p, repeats, seed) for p in range(plants)]
    res = run_map(run_plant, tasks, workers=workers, executor=executor,
                  chunksize=max(1, plants // 20))
    per_plant = {a: np.array([r[a].mean(axis=0) for r in res]) for a in ("S-ILC", "K-ILC")}
    summary = {"level": level_pct, "plants": plants, "repeats": repeats}
    for a, norms in per_plant.items():
        first, ss = norms[:, 1], steady_state(norms)
        summary[a] = {"E0": float(norms[:, 0].mean()),
                      "first": (float(first.mean()), float(first.std(ddof=1))),
                      "steady": (float(ss.mean()), float(ss.std(ddof=1)))}
    dfirst = per_plant["K-ILC"][:, 1] - per_plant["S-ILC"][:, 1]
    ss_s, ss_k = steady_state(per_plant["S-ILC"]), steady_state(per_plant["K-ILC"])
    rel_ss = (ss_s - ss_k) / ss_k
    summary["paired"] = {
        "first_K_minus_S": (float(dfirst.mean()), float(dfirst.std(ddof=1))),
        "first_S_better_frac": float(np.mean(dfirst > 0)),
        "ss_rel_S_minus_K": (float(rel_ss.mean()), float(rel_ss.std(ddof=1))),
        "ss_rel_max_abs": float(np.max(np.abs(rel_ss))),
        "ss_K_better_frac": float(np.mean(rel_ss > 0)),
        "iter_S_better": [float(np.mean(per_plant["K-ILC"][:, j] > per_plant["S-ILC"][:, j]))
                          for j in range(1, 6)],
    }
    return summary


def _gap(ours: float, thesis: float) -> str:
    return f"{100.0 * (ours - thesis) / thesis:+6.1f}%"


def print_table(rows: list[dict]) -> None:
    print("||E_j||_2: mean +- std over plants (each plant: mean over repeats); gap = ours vs "
          "thesis")
    print(f"{'level':>5} {'alg':6} {'E_0':>6} | {'first (j=1)':>13} {'thesis':>13} {'gap':>7} | "
          f"{'steady (20-30)':>14} {'thesis':>13} {'gap':>7}")
    for s in rows:
        for a in ("S-ILC", "K-ILC"):
            (fm, fs), (sm, sd) = s[a]["first"], s[a]["steady"]
            th = THESIS.get(s["level"], {}).get(a)
            tf = f"{th[0][0]:.2f} +- {th[0][1]:.2f}" if th else "-"
            ts = f"{th[1][0]:.2f} +- {th[1][1]:.2f}" if th else "-"
            gf = _gap(fm, th[0][0]) if th else ""
            gs = _gap(sm, th[1][0]) if th else ""
            print(f"{s['level']:>4}% {a:6} {s[a]['E0']:6.2f} | {fm:5.3f} +- {fs:5.3f} {tf:>13} "
                  f"{gf:>7} | {sm:6.4f} +- {sd:5.4f} {ts:>13} {gs:>7}")
    print("\nPer-plant paired differences (same plant, same noise):")
    print(f"{'level':>5} | {'first: K - S':>17} {'S better':>8} | "
          f"{'steady (S-K)/K':>17} {'max|.|':>7} {'K better':>8} | S better at j=1..5")
    for s in rows:
        p = s["paired"]
        dk, rs = p["first_K_minus_S"], p["ss_rel_S_minus_K"]
        print(f"{s['level']:>4}% | {dk[0]:+7.3f} +- {dk[1]:5.3f}"
              f" {100 * p['first_S_better_frac']:7.0f}% | {100 * rs[0]:+6.2f}% +- "
              f"{100 * rs[1]:5.2f}% {100 * p['ss_rel_max_abs']:6.2f}% "
              f"{100 * p['ss_K_better_frac']:7.0f}% | "
              + " ".join(f"{100 * f:3.0f}%" for f in p["iter_S_better"]))
    print("\nThesis claims, per level (verdict from the paired differences):")
    for s in rows:
        p, lv = s["paired"], s["level"]
        faster = p["first_K_minus_S"][0] > 0 and p["first_S_better_frac"] > 0.5
        same = abs(p["ss_rel_S_minus_K"][0]) < 0.05
        line = (f"{lv:>4}%: S-ILC faster (j=1): {'holds' if faster else 'does NOT hold'} "
                f"(S better on {100 * p['first_S_better_frac']:.0f}% of plants)")
        if lv <= 20:
            line += f"; same steady state: {'holds' if same else 'does NOT hold'}"
        else:
            ahead = p["ss_rel_S_minus_K"][0] > 0 and p["ss_K_better_frac"] > 0.5
            line += (f"; K-ILC ahead at steady state: {'holds' if ahead else 'does NOT hold'} "
                     f"(K better on {100 * p['ss_K_better_frac']:.0f}% of plants, mean "
                     f"{100 * p['ss_rel_S_minus_K'][0]:+.2f}%)")
        print(line)


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uncertainty", type=int, nargs="+", default=[5], help="levels in %%")
    ap.add_argument("--plants", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    add_executor_args(ap)
    ap.add_argument("--variant", nargs="+", default=["default"],
                    help=f"open-choice variants: {', '.join(VARIANTS)} or 'all'")
    ap.add_argument("--json", action="store_true", help="also print the summaries as JSON")
    args = ap.parse_args(argv)
    names = list(VARIANTS) if args.variant == ["all"] else args.variant
    everything = []
    sens = []
    for name in names:
        if name not in VARIANTS:
            ap.error(f"unknown variant {name!r}; known: {', '.join(VARIANTS)}")
        cfg = replace(StudyConfig(), **VARIANTS[name])
        t0 = time.perf_counter()
        with executor_from_args(args) as ex:
            rows = [run_study(cfg, lv, args.plants, args.repeats, args.seed, args.workers, ex)
                    for lv in args.uncertainty]
        wall = time.perf_counter() - t0
        for r in rows:
            r["variant"], r["config"] = name, asdict(cfg)
        everything += rows
        if len(names) == 1:
            print(f"variant {name}: {asdict(cfg)}")
            print(f"{args.plants} plants x {args.repeats} repeats, levels {args.uncertainty}, "
                  f"seed {args.seed}: wall {wall:.1f} s\n")
            print_table(rows)
        else:
            sens += [(name, r, wall) for r in rows]
    if sens:
        print(f"Sensitivity to the open choices ({args.plants} plants x {args.repeats} repeats, "
              f"seed {args.seed}); mean ||E||_2")
        print(f"{'variant':9} {'level':>5} | {'S first':>7} {'K first':>7} | {'S steady':>8} "
              f"{'K steady':>8} | {'S better j=1':>12} {'ss (S-K)/K':>10}")
        for name, r, _ in sens:
            p = r["paired"]
            print(f"{name:9} {r['level']:>4}% | {r['S-ILC']['first'][0]:7.3f} "
                  f"{r['K-ILC']['first'][0]:7.3f} | {r['S-ILC']['steady'][0]:8.4f} "
                  f"{r['K-ILC']['steady'][0]:8.4f} | {100 * p['first_S_better_frac']:11.0f}% "
                  f"{100 * p['ss_rel_S_minus_K'][0]:+9.2f}%")
    if args.json:
        print(json.dumps(everything, indent=1))
    return everything


if __name__ == "__main__":
    # run the importable copy: a Dask cluster unpickles the tasks by module name
    # (studies.table_9_2), which a worker can import and `__main__` it cannot
    from studies.table_9_2 import main as _main

    _main()

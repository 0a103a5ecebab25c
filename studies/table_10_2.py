"""Reproduce thesis §10.3 and Table 10.2: H-infinity transfer learning between two
mass-spring-dampers (Algorithm 4), Monte Carlo over the uncertain target.

Setting (§10.3, Table 10.1): source G_1 eq. (10.8) (w_S = 4, xi_S = 0.7), target G_2
eq. (10.9) (w_T = 1, xi_T = 0.8) with uniform +-20 % on w_T and xi_T; 100 target samples;
output disturbance 0.1 sin(2t) and Gaussian noise (std 0.01) on both systems; Y_d = 0.5 sin t;
S-ILC with W_u = 0, W_du = 0.1 I, W_e = I, P(0) = 10, R = 0.01, Q = 0.1; 10 S-ILC trials on
the source; W = makeweight(40, 2, 0.99); map structure eq. (10.10).

Open choices (defaults; each switchable with ``--variant``, see ``VARIANTS``):

* map: synthesised here, robust over the +-20 % box (4 corners + 100 uniform samples, seed
  1, min-max only); ``thesis``: eq. (10.11) as printed; ``nominal``: the nominal map
  (= G_2^-1 G_1, exact in the structure); ``tiebreak``: the l2 second stage;
* t_ILC = 0.01 s, 4 s trial (N = 400); ``T05``: t_ILC = 0.05 s; ``T8``: 8 s trial;
* set-point transfer with first-order hold (``zoh``, ``tustin`` switch it);
* source: U_1 = Y_d, 10 trials and 10 updates, u_1^L = U_11 (Algorithm 4); one source run
  (seeded noise) shared by all target samples; ``U0zero``: U_1 = 0;
* target, "first iteration" = trial j = 1 of Algorithm 4: with TL U_{1,T} = M u_1^L, without
  TL U_{1,T} = Y_d (the same first input as the source); ``afterupdate``: the trial after one
  S-ILC update from those inputs (Ch. 9's reading of "first iteration");
* true plants lifted exactly (ZOH at t_ILC); learning uses the nominal models; fresh noise
  per trial; table statistics: mean +- std (ddof 1) over the target samples.

Run ``python -m studies.table_10_2`` (Table 10.2), ``--variant all --samples 30`` (sensitivity).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import asdict, dataclass, replace  # noqa: E402

import numpy as np  # noqa: E402

from gcs.learning import QILCWeights, SILCParams, SmootherILC, lift_continuous  # noqa: E402
from gcs.transfer import (  # noqa: E402
    MapStructure,
    SynthesisOptions,
    TransferMap,
    learn,
    makeweight,
    second_order,
    second_order_family,
    synthesize_map,
    transfer_setpoints,
    weighted_norm,
)
from learnfly.parallel import add_executor_args, executor_from_args, run_map  # noqa: E402

WS, XS, WT, XT = 4.0, 0.7, 1.0, 0.8  # eq. (10.8)-(10.9)
M_1011 = ((0.823, 1.464, 1.0), (0.043, 0.272, 1.0))  # eq. (10.11)
THESIS = {"TL": (1.19, 0.48), "No TL": (6.65, 0.26), "reduction": 82.0}  # Table 10.2
PARAMS = SILCParams(P0=10.0, R=0.01, Q=0.1, weights=QILCWeights(W_e=1.0, W_du=0.1, W_u=0.0))
W = makeweight(40.0, 2.0, 0.99)


@dataclass(frozen=True)
class StudyConfig:
    t_ilc: float = 0.01
    trial_s: float = 4.0
    n_source: int = 10
    n_target: int = 10
    noise_std: float = 0.01
    rel: float = 0.2
    map: str = "robust"  # "thesis", "nominal"
    tiebreak: str = "none"
    hold: str = "foh"  # "zoh", "tustin"
    u0: str = "yd"  # "zero"
    first: str = "trial1"  # "afterupdate"
    synth_samples: int = 100


VARIANTS: dict[str, dict] = {
    "default": {},
    "thesis": {"map": "thesis"},
    "nominal": {"map": "nominal"},
    "tiebreak": {"tiebreak": "l2"},
    "zoh": {"hold": "zoh"},
    "tustin": {"hold": "tustin"},
    "T05": {"t_ilc": 0.05},
    "T05zoh": {"t_ilc": 0.05, "hold": "zoh"},
    "T8": {"trial_s": 8.0},
    "U0zero": {"u0": "zero"},
    "afterupdate": {"first": "afterupdate"},
}


@functools.lru_cache(maxsize=4)
def design_map(cfg: StudyConfig) -> TransferMap | tuple:
    """The transfer map of the configuration (synthesised, or eq. 10.11)."""
    if cfg.map == "thesis":
        return M_1011
    G1, G2 = second_order(WS, XS), second_order(WT, XT)
    targets = ([G2] if cfg.map == "nominal" else
               second_order_family(WT, XT, cfg.rel, cfg.synth_samples, seed=1))
    return synthesize_map(G1, targets, W, MapStructure(2, 2), nominal=G2,
                          options=SynthesisOptions(tiebreak=cfg.tiebreak))


@functools.lru_cache(maxsize=4)
def _setup(cfg: StudyConfig):
    N = round(cfg.trial_s / cfg.t_ilc)
    F1 = lift_continuous(second_order(WS, XS).tf(), cfg.t_ilc, N)
    F2 = lift_continuous(second_order(WT, XT).tf(), cfg.t_ilc, N, shift=F1.shift)
    t = F1.output_times()
    return F1, F2, SmootherILC(F1, PARAMS), SmootherILC(F2, PARAMS), 0.5 * np.sin(t), \
        0.1 * np.sin(2.0 * t)


def source_table(cfg: StudyConfig, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 4, source phase: u_1^L and ||E_j||_2 of the source trials."""
    F1, _, silc1, _, Y_d, D = _setup(cfg)
    Fs = F1.F_axis(0)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))

    def trial(j, U):
        return Fs @ U + D + cfg.noise_std * rng.standard_normal(U.size)

    U_first = Y_d.copy() if cfg.u0 == "yd" else np.zeros_like(Y_d)
    run = learn(silc1, trial, U_first, Y_d, cfg.n_source, final_update=True)
    return run.U_next, run.norms


def run_target(task) -> dict:
    """One target sample: ||E_j||_2, j = 1..n_target, with and without TL (common noise)."""
    cfg, U2, k, seed = task
    F1, _, _, silc2, Y_d, D = _setup(cfg)
    ss = np.random.SeedSequence([seed, 2, k])
    a, b = np.random.default_rng(ss.spawn(1)[0]).uniform(-1.0, 1.0, 2)
    wn, xi = WT * (1 + cfg.rel * a), XT * (1 + cfg.rel * b)
    Ft = lift_continuous(second_order(wn, xi).tf(), cfg.t_ilc, F1.n_samples,
                         shift=F1.shift).F_axis(0)
    noise = cfg.noise_std * np.random.default_rng(ss.spawn(2)[1]).standard_normal(
        (cfg.n_target + 1, Y_d.size))
    out = {"wn": wn, "xi": xi}
    U_noTL = Y_d.copy() if cfg.u0 == "yd" else np.zeros_like(Y_d)
    for name, U1 in (("TL", U2), ("No TL", U_noTL)):
        run = learn(silc2, lambda j, U: Ft @ U + D + noise[j], U1, Y_d, cfg.n_target + 1,
                    final_update=False)
        out[name] = run.norms  # index 0 = trial j = 1
    return out


def run_study(cfg: StudyConfig, samples: int, seed: int = 0, workers: int | None = None,
              executor=None):
    M = design_map(cfg)
    U1_L, src_norms = source_table(cfg, seed)
    U2 = transfer_setpoints(M, U1_L, cfg.t_ilc, cfg.hold)
    res = run_map(run_target, [(cfg, U2, k, seed) for k in range(samples)], workers=workers,
                  executor=executor, chunksize=max(1, samples // 20))
    i = 0 if cfg.first == "trial1" else 1
    norms = {n: np.array([r[n] for r in res]) for n in ("TL", "No TL")}
    first = {n: v[:, i] for n, v in norms.items()}
    red = 100.0 * (1.0 - first["TL"].mean() / first["No TL"].mean())
    return {"config": asdict(cfg), "samples": samples, "source_norms": src_norms.tolist(),
            "first": {n: (float(v.mean()), float(v.std(ddof=1))) for n, v in first.items()},
            "reduction": float(red),
            "paired_reduction": float(100.0 * np.mean(1.0 - first["TL"] / first["No TL"])),
            "mean_by_iter": {n: v.mean(axis=0).tolist() for n, v in norms.items()},
            "map": M}


def print_map(M) -> None:
    G1, G2 = second_order(WS, XS), second_order(WT, XT)
    check = second_order_family(WT, XT, 0.2, 400, seed=99)  # independent of the design set
    design = second_order_family(WT, XT, 0.2, 100, seed=1)
    rows = [("eq. (10.11)", M_1011), ("this run", M)]
    print("Transfer map (structure eq. 10.10) and worst-case ||W (G1 - G2 M)||_inf "
          "(control.norm):")
    print(f"{'map':12} {'a1':>7} {'a2':>7} {'b1':>7} {'b2':>7} | {'nominal':>8} "
          f"{'design set':>10} {'check set':>9}")
    for name, m in rows:
        num, den = (m.num, m.den) if isinstance(m, TransferMap) else m
        nn = weighted_norm((num, den), G1, [G2], W)[0]
        nd = weighted_norm((num, den), G1, design, W).max()
        nc = weighted_norm((num, den), G1, check, W).max()
        print(f"{name:12} {num[0]:7.3f} {num[1]:7.3f} {den[0]:7.3f} {den[1]:7.3f} | "
              f"{nn:8.4f} {nd:10.5f} {nc:9.5f}")
    print("design set: 4 corners + 100 uniform samples of the +-20 % box (seed 1); check set: "
          "4 corners + 400 others (seed 99)\n")


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    add_executor_args(ap)
    ap.add_argument("--variant", nargs="+", default=["default"],
                    help=f"open-choice variants: {', '.join(VARIANTS)} or 'all'")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    names = list(VARIANTS) if args.variant == ["all"] else args.variant
    rows = []
    for name in names:
        if name not in VARIANTS:
            ap.error(f"unknown variant {name!r}; known: {', '.join(VARIANTS)}")
        cfg = replace(StudyConfig(), **VARIANTS[name])
        t0 = time.perf_counter()
        with executor_from_args(args) as ex:
            r = run_study(cfg, args.samples, args.seed, args.workers, ex)
        r["variant"], r["wall_s"] = name, time.perf_counter() - t0
        rows.append(r)
        if len(names) == 1:
            print(f"variant {name}: {asdict(cfg)}\n{args.samples} target samples, seed "
                  f"{args.seed}, wall {r['wall_s']:.1f} s\n")
            print_map(r["map"])
            print("Source ||E_j||_2, j = 1..10:", " ".join(f"{x:.2f}" for x in r["source_norms"]))
            print("\nTable 10.2: first-iteration ||E||_2 on the target, mean +- std over samples")
            print(f"{'':8} {'this run':>15} {'thesis':>13}")
            for n in ("TL", "No TL"):
                print(f"{n:8} {r['first'][n][0]:6.2f} +- {r['first'][n][1]:4.2f}   "
                      f"{THESIS[n][0]:5.2f} +- {THESIS[n][1]:4.2f}")
            print(f"reduction {r['reduction']:.1f} % (of the means; mean of per-sample "
                  f"reductions {r['paired_reduction']:.1f} %), thesis {THESIS['reduction']:.0f} %")
            print("\nMean ||E_j||_2 over samples, target trials j = 1..11 (Fig. 10.7):")
            for n in ("TL", "No TL"):
                print(f"{n:6}", " ".join(f"{x:5.2f}" for x in r["mean_by_iter"][n]))
    if len(names) > 1:
        print(f"Sensitivity to the open choices ({args.samples} samples, seed {args.seed})")
        print(f"{'variant':12} {'TL':>13} {'No TL':>13} {'reduction':>9}  map a1 a2 b1 b2")
        for r in rows:
            m = r["map"]
            num, den = (m.num, m.den) if isinstance(m, TransferMap) else m
            print(f"{r['variant']:12} {r['first']['TL'][0]:5.2f} +- {r['first']['TL'][1]:4.2f} "
                  f"{r['first']['No TL'][0]:5.2f} +- {r['first']['No TL'][1]:4.2f} "
                  f"{r['reduction']:8.1f}%  {num[0]:.3f} {num[1]:.3f} {den[0]:.3f} {den[1]:.3f}")
    if args.json:
        print(json.dumps([{k: v for k, v in r.items() if k != "map"} for r in rows], indent=1))
    return rows


if __name__ == "__main__":
    # run the importable copy: a Dask cluster unpickles the tasks by module name
    # (studies.table_10_2), which a worker can import and `__main__` it cannot
    from studies.table_10_2 import main as _main

    _main()

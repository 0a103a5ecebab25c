"""Reproduce Table 6.2 (ABS Monte Carlo, Section 6.5.4) and the robustness study of 6.5.3.

Usage::

    python studies/table_6_2.py [--runs 500] [--samples 10000] [--workers 2] [--seed 62]
                                [--dist uniform|normal3] [--out DIR] [--no-plots]

Each Monte Carlo run simulates the breadboard in the time domain with an uncertain plant
(ABS masses +-0.1 kg, locations +-0.05 m; unbalance masses +-0.2 kg, locations +-0.1 m;
compensated disturbance amplitude +-0.05 N, phase +-0.1 rad) under the LQ-HC law built on
the nominal T-matrix, and reports |force| and |torque| at the last of 5 iterations.
The robustness study draws ``--samples`` ABS perturbations and evaluates
``rho_s(K_hat Delta T)`` (eq. 5.54), the bound of eq. (5.55) and ``||K_hat|| ||Delta T||``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from learnfly.parallel import run_map
from studies.harmonic import abs_breadboard as ab
from studies.harmonic import abs_sim

THESIS = {"Mean": (0.003, 0.007), "Standard Deviation": (0.007, 0.006),
          "Minimum": (0.001, 0.001), "Maximum": (0.029, 0.022)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=500, help="Monte Carlo runs (%(default)s)")
    ap.add_argument("--samples", type=int, default=10000,
                    help="robustness samples, Section 6.5.3 (%(default)s)")
    ap.add_argument("--workers", type=int, default=2, help="processes (%(default)s)")
    ap.add_argument("--seed", type=int, default=62, help="master seed (%(default)s)")
    ap.add_argument("--dist", choices=("uniform", "normal3"), default="uniform",
                    help="uniform on the +- ranges, or normal with +- = 3 sigma")
    ap.add_argument("--out", type=Path, default=Path("runs/studies/table_6_2"),
                    help="directory for PNG figures (default: %(default)s)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    args = ap.parse_args(argv)

    items = [(args.seed, i, args.dist) for i in range(args.runs)]
    out = run_map(abs_sim.mc_run, items, workers=args.workers, chunksize=10)
    loads = np.array([o[0] for o in out])
    sat = np.array([o[1] for o in out])
    d = np.array([o[2] for o in out])
    f_thr, t_thr = abs_sim.THRESHOLDS
    below = (loads[:, 0] < f_thr) & (loads[:, 1] < t_thr)

    print(f"Table 6.2: {args.runs} runs, dist = {args.dist}, seed = {args.seed}; "
          "|loads| at the last iteration (4 updates of 200 s)")
    print(f"{'Statistic':22s}{'Force [N]':>12s}{'Torque [Nm]':>13s}   | thesis F / T")
    stats = {"Mean": loads.mean(0), "Standard Deviation": loads.std(0),
             "Minimum": loads.min(0), "Maximum": loads.max(0)}
    for k, v in stats.items():
        print(f"{k:22s}{v[0]:12.4f}{v[1]:13.4f}   | {THESIS[k][0]:.3f} / {THESIS[k][1]:.3f}")
    print(f"below thresholds ({f_thr} N, {t_thr} Nm): {below.sum()}/{args.runs}; "
          f"stroke limit hit: {sat.sum()}/{args.runs}")
    dS_cap = max(abs(m) for m in ab.sizing_map(ab.AbsParams())[0]) * 0.5
    outside = np.abs(d[:, 0]) > dS_cap
    print(f"runs whose true |dS1| exceeds the ABS capability m_1 * 0.5 m = {dS_cap:.2f} kg m: "
          f"{outside.sum()}; failing runs all among them: "
          f"{bool(np.all(outside[~below]))}")
    if (~outside).any():
        fe = loads[~outside]
        print(f"feasible runs only ({(~outside).sum()}): mean {fe.mean(0)}, max {fe.max(0)}, "
              f"all below thresholds: {bool(np.all((fe[:, 0] < f_thr) & (fe[:, 1] < t_thr)))}")

    chunk = 500
    n_chunks = -(-args.samples // chunk)
    rob_items = [(args.seed, c * chunk, min(chunk, args.samples - c * chunk))
                 for c in range(n_chunks)]
    rob = np.vstack(run_map(abs_sim.robustness_chunk, rob_items, workers=args.workers))
    print(f"\nRobustness, Section 6.5.3 ({rob.shape[0]} samples; ABS masses +-0.1 kg, "
          "locations +-0.05 m; Q = 10 I, R = I):")
    print(f"  max rho_s(K_hat Delta T) (exact, eq. 5.54)      = {rob[:, 0].max():.4f}"
          "   | thesis: 0.0579")
    print(f"  max sigma_max(K_hat) sigma_max(Delta T)          = {rob[:, 2].max():.4f}")
    print(f"  max bound of eq. (5.55) as printed               = {rob[:, 1].max():.4f}")
    ok = bool(below.all() and rob[:, 0].max() < 1)
    print(f"all runs below thresholds and rho_s < 1: {ok}")

    if not args.no_plots:
        plots(args.out, args.seed, args.dist, min(args.runs, 40))
    return 0


def plots(out: Path, seed: int, dist: str, n: int) -> None:
    """Figs. 6.8-6.9: torque and force of the first ``n`` Monte Carlo runs."""
    import matplotlib

    matplotlib.use("Agg")
    from dataclasses import replace

    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    runs = [abs_sim.run_case(replace(abs_sim.mc_seed_case((seed, i, dist)), record=True))
            for i in range(n)]
    for ch, name, fig_no in ((1, "Torque [Nm]", "6_8_torque_mc"), (0, "Force [N]",
                                                                   "6_9_force_mc")):
        fig, ax = plt.subplots()
        for r in runs:
            ax.plot(r.t, r.y[:, ch], lw=0.3)
        ax.set(xlabel="t [s]", ylabel=name, title=f"Monte Carlo ({n} runs)")
        fig.savefig(out / f"fig_{fig_no}.png", dpi=120)
    plt.close("all")
    print(f"figures written to {out}/")


if __name__ == "__main__":
    raise SystemExit(main())

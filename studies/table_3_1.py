"""Reproduce thesis Table 3.1 (congelation-of-variables tracking, scalar plant, §3.5).

Usage::

    python -m studies.table_3_1                       # all theta(t) variants, 100 s
    python -m studies.table_3_1 --variant baseline --horizon 50 --out /tmp/fig

Prints ||e||_2 / ||e||_inf of Controllers A, B, C next to the thesis values and saves
Figs. 3.3-3.6 (theta, error, input, input spectrum) as PNG for the first variant.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from studies.congelation.metrics import ErrorNorms, error_norms
from studies.congelation.report import format_table, ordering_checks, plot_lines, plot_spectra
from studies.congelation.scalar import (
    VARIANTS,
    ControllerA,
    ControllerB,
    ControllerC,
    ScalarResult,
    ThetaProfile,
    simulate,
)

#: Table 3.1 of the thesis: (||e||_2, ||e||_inf).
THESIS_3_1 = {"A": (1.58, 0.17), "B": (15.79, 0.25), "C": (7.30, 0.23)}


def run_variant(
    theta: ThetaProfile, horizon: float, dt_log: float = 0.01, rtol: float = 1e-8
) -> tuple[dict[str, ScalarResult], dict[str, ErrorNorms]]:
    """Simulate Controllers A, B, C (§3.5 parameters) on one theta profile."""
    controllers = {"A": ControllerA(), "B": ControllerB(), "C": ControllerC()}
    results = {n: simulate(theta, c, horizon, dt_log=dt_log, rtol=rtol, atol=rtol * 1e-2)
               for n, c in controllers.items()}
    return results, {n: error_norms(r.t, r.e) for n, r in results.items()}


def save_figures(out: Path, results: dict[str, ScalarResult], dt_log: float) -> list[Path]:
    """Figs. 3.3 (theta), 3.4 (error), 3.5 (input), 3.6 (input spectrum)."""
    out.mkdir(parents=True, exist_ok=True)
    r0 = results["A"]
    paths = [out / n for n in ("fig3_3_theta.png", "fig3_4_error.png", "fig3_5_input.png",
                               "fig3_6_input_spectrum.png")]
    plot_lines(paths[0], r0.t, {"theta": r0.theta}, "theta [-]",
               "Fig. 3.3 time-varying parameter")
    plot_lines(paths[1], r0.t, {f"Controller {n}": r.e for n, r in results.items()},
               "e = x - x_r", "Fig. 3.4 error")
    plot_lines(paths[2], r0.t, {f"Controller {n}": r.u for n, r in results.items()},
               "u", "Fig. 3.5 input")
    plot_spectra(paths[3], dt_log, {f"Controller {n}": r.u for n, r in results.items()},
                 "Fig. 3.6 single-sided amplitude spectrum of u")
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--horizon", type=float, default=100.0, help="simulated time [s] (100)")
    p.add_argument("--variant", choices=[*VARIANTS, "all"], default="all",
                   help="theta(t) profile (default: all, figures for the first)")
    p.add_argument("--dt-log", type=float, default=0.01, help="log step [s] of ||e||_2 (0.01)")
    p.add_argument("--rtol", type=float, default=1e-8, help="solver rtol (atol = rtol/100)")
    p.add_argument("--out", type=Path, default=Path("runs/studies/table_3_1"),
                   help="directory for PNG figures (runs/studies/table_3_1)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    a = p.parse_args(argv)
    names = list(VARIANTS) if a.variant == "all" else [a.variant]
    summary = []
    for i, name in enumerate(names):
        th = VARIANTS[name]
        results, norms = run_variant(th, a.horizon, a.dt_log, a.rtol)
        print(format_table(f"Table 3.1, theta variant '{name}' (delta_Delta_theta <= "
                           f"{th.delta_bound:.2f}), horizon {a.horizon:g} s", norms, THESIS_3_1))
        for k, v in ordering_checks(norms).items():
            print(f"  {k}: {'yes' if v else 'NO'}")
        print("  final theta_hat: " + ", ".join(
            f"{n} {r.xi[-1, 0]:.3f}" for n, r in results.items())
              + f"; A delta_hat {results['A'].xi[-1, 1]:.3f}")
        print()
        summary.append((name, norms))
        if i == 0 and not a.no_figures:
            for path in save_figures(a.out / name, results, a.dt_log):
                print(f"  wrote {path}")
            print()
    print("Summary (||e||_2 | ||e||_inf):  A / B / C")
    print(f"  {'thesis':10s} " + " / ".join(f"{v[0]:.2f}" for v in THESIS_3_1.values())
          + "  |  " + " / ".join(f"{v[1]:.2f}" for v in THESIS_3_1.values()))
    for name, n in summary:
        print(f"  {name:10s} " + " / ".join(f"{n[c].l2_samples:.2f}" for c in "ABC")
              + "  |  " + " / ".join(f"{n[c].linf:.3f}" for c in "ABC"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Reproduce thesis Table 4.1 and Figs. 4.1-4.5 (spacecraft with time-varying inertia, §4.5).

Usage::

    python -m studies.table_4_1                        # all J1(t) variants, 100 s
    python -m studies.table_4_1 --variant baseline --horizon 30 --out /tmp/fig

Runs the detumbling manoeuvre (eqs. 4.10, 4.12; Figs. 4.1-4.2) and the motion-to-motion
manoeuvre with Controllers A, B, C (Table 4.1, Figs. 4.3-4.5), prints the error norms
next to the thesis values and saves the figures as PNG for the first variant.

||e|| is reported on t >= --t-skip (default 1 s) because the initial error
|e(0)| = |[0.1 0.1 0.1]| = 0.173 rad/s, common to all controllers, already exceeds the
thesis' Controller A values (0.14 and 0.03); full-horizon norms are printed too.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from studies.congelation.metrics import ErrorNorms, error_norms
from studies.congelation.report import format_table, ordering_checks, plot_lines, plot_spectra
from studies.congelation.spacecraft import (
    VARIANTS,
    DetumblingController,
    InertiaProfile,
    SpacecraftResult,
    TrackingController,
    simulate,
)

#: Table 4.1 of the thesis: (||e||_2, ||e||_inf) [rad/s].
THESIS_4_1 = {"A": (0.14, 0.03), "B": (10.47, 0.32), "C": (9.29, 0.17)}
OMEGA0_DETUMBLE = (20.0, -5.0, 15.0)  # rad/s, §4.5.1
OMEGA0_TRACK = (0.1, 0.1, 0.1)  # rad/s, §4.5.2


def run_detumbling(inertia: InertiaProfile, horizon: float, dt_log: float = 0.01,
                   rtol: float = 1e-8) -> SpacecraftResult:
    """Motion-to-rest with K_v = 0.1 I, gamma = 10, sigma_hat(0) = 0 (§4.5.1)."""
    return simulate(inertia, DetumblingController(), horizon, OMEGA0_DETUMBLE,
                    dt_log=dt_log, rtol=rtol, atol=rtol * 1e-2)


def run_tracking(
    inertia: InertiaProfile, horizon: float, dt_log: float = 0.01, rtol: float = 1e-8,
    t_skip: float = 1.0,
) -> tuple[dict[str, SpacecraftResult], dict[str, ErrorNorms], dict[str, ErrorNorms]]:
    """Controllers A, B, C with the §4.5.2 parameters; norms on t >= t_skip and full."""
    res = {}
    for v in "ABC":
        c = TrackingController(variant=v, Delta_J_max=inertia.Delta_J_max,
                               J_dot_max=inertia.J_dot_max)
        res[v] = simulate(inertia, c, horizon, OMEGA0_TRACK, dt_log=dt_log, rtol=rtol,
                          atol=rtol * 1e-2)
    keep = res["A"].t >= t_skip - 1e-9
    skip = {v: error_norms(r.t[keep], r.e[keep]) for v, r in res.items()}
    full = {v: error_norms(r.t, r.e) for v, r in res.items()}
    return res, skip, full


def save_figures(out: Path, det: SpacecraftResult, res: dict[str, SpacecraftResult],
                 dt_log: float) -> list[Path]:
    """Figs. 4.1 (detumbling omega), 4.2 (its torque), 4.3 (|e|), 4.4 (torques), 4.5."""
    out.mkdir(parents=True, exist_ok=True)
    xyz = ("x", "y", "z")
    paths = [out / n for n in ("fig4_1_detumbling_omega.png", "fig4_2_detumbling_torque.png",
                               "fig4_3_error_norm.png", "fig4_4_torque.png",
                               "fig4_5_u1_spectrum.png")]
    plot_lines(paths[0], det.t, {"omega": det.omega}, "omega [rad/s]",
               "Fig. 4.1 angular velocity, motion-to-rest", labels=xyz)
    plot_lines(paths[1], det.t, {"u": det.u}, "u [N m]",
               "Fig. 4.2 control torque, motion-to-rest", labels=xyz)
    t = res["A"].t
    plot_lines(paths[2], t, {f"Controller {v}": np.linalg.norm(r.e, axis=1)
                             for v, r in res.items()}, "|e| [rad/s]",
               "Fig. 4.3 error 2-norm")
    plot_lines(paths[3], t, {f"{v}": r.u for v, r in res.items()}, "u [N m]",
               "Fig. 4.4 control torque, motion-to-motion", labels=("u1", "u2", "u3"))
    plot_spectra(paths[4], dt_log, {f"Controller {v}": r.u[:, 0] for v, r in res.items()},
                 "Fig. 4.5 single-sided amplitude spectrum of u1")
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--horizon", type=float, default=100.0, help="tracking time [s] (100)")
    p.add_argument("--detumble-horizon", type=float, default=20.0,
                   help="detumbling time [s] (20)")
    p.add_argument("--variant", choices=[*VARIANTS, "all"], default="all",
                   help="J1(t) profile (default: all, figures for the first)")
    p.add_argument("--t-skip", type=float, default=1.0,
                   help="norms over t >= t_skip [s] (1.0); full-horizon norms printed too")
    p.add_argument("--dt-log", type=float, default=0.01, help="log step [s] of ||e||_2 (0.01)")
    p.add_argument("--rtol", type=float, default=1e-8, help="solver rtol (atol = rtol/100)")
    p.add_argument("--out", type=Path, default=Path("runs/studies/table_4_1"),
                   help="directory for PNG figures (runs/studies/table_4_1)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    a = p.parse_args(argv)
    names = list(VARIANTS) if a.variant == "all" else [a.variant]
    summary = []
    for i, name in enumerate(names):
        inr = VARIANTS[name]
        det = run_detumbling(inr, a.detumble_horizon, a.dt_log, a.rtol)
        print(f"J1 variant '{name}': max|Delta_J| = {inr.Delta_J_max.max():.2f} kg m^2, "
              f"sigma = max ||dJ/dt||_2 = {inr.sigma:.2f} kg m^2/s")
        side = "below" if 0.1 < inr.remark18_margin else "above"
        print(f"Detumbling: Remark 18 needs K_v > -dJ/dt/2, i.e. k_v > "
              f"{inr.remark18_margin:.3f}; used k_v = 0.1 ({side} the bound). "
              f"|omega(0)| = {np.linalg.norm(det.omega[0]):.2f}, "
              f"|omega({a.detumble_horizon:g} s)| = {np.linalg.norm(det.omega[-1]):.2e} rad/s, "
              f"sigma_hat -> {det.xi[-1, 0]:.1f}, max|u| = {np.abs(det.u).max():.0f} N m")
        res, skip, full = run_tracking(inr, a.horizon, a.dt_log, a.rtol, a.t_skip)
        print(format_table(f"Table 4.1, J1 variant '{name}', t in [{a.t_skip:g}, "
                           f"{a.horizon:g}] s", skip, THESIS_4_1))
        for k, v in ordering_checks(skip).items():
            print(f"  {k}: {'yes' if v else 'NO'}")
        print("  full horizon [0, T]: ||e||_2 " + " / ".join(
            f"{full[v].l2_samples:.3f}" for v in "ABC") + ", ||e||_inf " + " / ".join(
            f"{full[v].linf:.3f}" for v in "ABC"))
        print("  final |theta_hat|: " + ", ".join(
            f"{v} {np.linalg.norm(r.xi[-1]):.2f}" for v, r in res.items()))
        print()
        summary.append((name, skip))
        if i == 0 and not a.no_figures:
            for path in save_figures(a.out / name, det, res, a.dt_log):
                print(f"  wrote {path}")
            print()
    print(f"Summary on t >= {a.t_skip:g} s (||e||_2 | ||e||_inf):  A / B / C")
    print(f"  {'thesis':10s} " + " / ".join(f"{v[0]:.2f}" for v in THESIS_4_1.values())
          + "  |  " + " / ".join(f"{v[1]:.2f}" for v in THESIS_4_1.values()))
    for name, n in summary:
        print(f"  {name:10s} " + " / ".join(f"{n[c].l2_samples:.2f}" for c in "ABC")
              + "  |  " + " / ".join(f"{n[c].linf:.3f}" for c in "ABC"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

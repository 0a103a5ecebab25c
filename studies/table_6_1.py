"""Reproduce Table 6.1 (ABS breadboard, ideal case: T known) and Figs. 6.4-6.7.

Usage::

    python studies/table_6_1.py [--out DIR] [--no-plots]

Prints the ABS T- and W-matrices (eqs. 6.45, 6.47), the sizing margin (eqs. 6.55-6.56),
the alpha tuning sweep (Fig. 6.5), the time-domain HC run of Section 6.5.4 next to
Table 6.1, the one-step convergence of eq. (5.46), the HTM truncation check, and the
sensitivity of the result to the (unspecified) actuator and sensor time constants.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from studies.harmonic import abs_breadboard as ab
from studies.harmonic import abs_sim, core

THESIS_LOADS = [(-1.008, -4.340), (-0.003, -0.007)]
THESIS_S = (-0.3251, -0.3583, 0.3583)


def print_table(res: abs_sim.AbsResult) -> None:
    """Table 6.1 layout: one column per iteration, thesis values alongside."""
    L = res.loads
    n = L.shape[0]
    head = "".join(f"{k:>10d}" for k in range(n))
    print(f"{'Iteration':28s}{head}   | thesis: 0 / 1-2-3-4")
    rows = [("Force amplitude [N]", L[:, 0], "-1.008 / -0.003"),
            ("Torque amplitude [Nm]", L[:, 1], "-4.340 / -0.007")]
    for i in range(3):
        rows.append((f"Actual s_{i + 1} [m]", res.s_actual[:, i],
                     f"0 / {THESIS_S[i]:+.4f}"))
    for i in range(3):
        rows.append((f"Computed s_{i + 1} [m]", res.s_computed[:, i],
                     f"{THESIS_S[i]:+.4f} / {THESIS_S[i]:+.4f}"))
    for name, vals, th in rows:
        print(f"{name:28s}" + "".join(f"{v:10.4f}" for v in vals) + f"   | {th}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/studies/table_6_1"),
                    help="directory for PNG figures (default: %(default)s)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    args = ap.parse_args(argv)
    np.set_printoptions(precision=5, suppress=True)

    p = ab.AbsParams()
    T, W = ab.t_and_w(p)
    d = ab.unbalance(list(abs_sim.NOMINAL_UNBALANCE))
    Q, R = 10.0 * np.eye(4), np.eye(3)  # Section 6.5.3, alpha = 10
    print(f"Omega = {p.Omega_rpm} rpm = {p.Omega:.5f} rad/s; actuators omega_a = "
          f"{p.omega_a} rad/s, sensors omega_s = {p.omega_s} rad/s (critically damped)")
    print("T (eq. 6.45), rows [f_c, tau_c, f_s, tau_s]:\n", T)
    print("W (eq. 6.47):\n", W)
    print(f"unbalance d = [dS1, dJ13] = {d} (kg m, kg m^2)")

    Ts, errs = [], []
    for K in (1, 2, 3, 5):
        Ts.append(ab.t_and_w(p, K)[0])
    errs = [np.linalg.norm(Tk - Ts[-1]) / np.linalg.norm(Ts[-1]) for Tk in Ts]
    print("HTM truncation (eq. 6.54 is order 1): rel. change of T vs order 5:",
          ", ".join(f"K={k}: {e:.1e}" for k, e in zip((1, 2, 3, 5), errs, strict=True)))

    margin, facets = ab.sizing_margin(p)
    print(f"\nSizing (eqs. 6.55-6.56): rectangle |dS1|<=2.2, |dJ13|<=4.5 fits scaled by "
          f"{1 + margin:.4f} -> margin {100 * margin:.1f}% (thesis: >= 5%)")
    for n, lam in facets:
        print(f"  facet normal {n}: margin {100 * (lam - 1):.1f}%")

    print("\nalpha sweep (eq. 5.48, worst case d = +-(2.2, -4.5)): residual |f|, |tau|")
    alphas = np.logspace(-1, 2, 7)
    sweep = []
    for a in alphas:
        Y = core.k_lq(T, a * np.eye(4), R) @ W @ np.array([2.2, -4.5])
        sweep.append((np.hypot(Y[0], Y[2]), np.hypot(Y[1], Y[3])))
        print(f"  alpha = {a:8.3f}: |f| = {sweep[-1][0]:.4f} N, |tau| = {sweep[-1][1]:.4f} Nm")
    print(f"  thresholds: {abs_sim.THRESHOLDS[0]} N, {abs_sim.THRESHOLDS[1]} Nm")

    print("\nTable 6.1 (time-domain simulation, T known, Delta t = 200 s, "
          "harmonics from the last 10 revolutions)")
    res = abs_sim.run_case(abs_sim.AbsCase(record=not args.no_plots))
    print_table(res)
    s1 = res.s_computed[0]
    err = np.abs(s1 - THESIS_S) / np.abs(THESIS_S)
    f1, t1 = np.abs(res.loads[1:]).max(axis=0)
    ok = bool(np.all(err < 0.02) and f1 < abs_sim.THRESHOLDS[0] and t1 < abs_sim.THRESHOLDS[1])
    print(f"positions vs thesis: rel. error {np.round(100 * err, 2)} %; max residual after "
          f"update |f| = {f1:.4f} N, |tau| = {t1:.4f} Nm -> {'PASS' if ok else 'FAIL'}")

    K = core.lq_gain(T, Q, R)
    A_T = core.a_t_matrix(T, K)
    Y0, U0 = W @ d, np.zeros(3)
    x1 = A_T @ np.concatenate([Y0, U0])
    x2 = A_T @ x1
    print(f"\nOne-step convergence, eq. (5.46): ||A_T^2 - A_T|| = "
          f"{np.linalg.norm(A_T @ A_T - A_T):.1e}; model Y(1) = {x1[:4]}, "
          f"Y(2) = {x2[:4]}; U(1) = U(2) = {x1[4:]}")
    print(f"K_LQ D (eq. 5.48) = {core.k_lq(T, Q, R) @ Y0}; simulated Y(1..4):\n{res.Y[1:]}")

    print("\nSensitivity to the chosen time constants (positions after one update, "
          "residual |f|, |tau| at the last iteration):")
    for w_a in (0.5, 1.0, 5.0):
        for w_s in (5.0, 20.0, 100.0):
            pp = p.with_(omega_a=w_a, omega_s=w_s)
            r = abs_sim.run_case(abs_sim.AbsCase(plant=pp, design=pp))
            print(f"  omega_a = {w_a:4.1f}, omega_s = {w_s:5.1f}: s = {r.s_computed[0]}, "
                  f"|f| = {abs(r.loads[-1, 0]):.4f} N, |tau| = {abs(r.loads[-1, 1]):.4f} Nm")

    if not args.no_plots:
        plots(args.out, p, res, alphas, np.array(sweep))
    return 0 if ok else 1


def plots(out: Path, p: ab.AbsParams, res: abs_sim.AbsResult, alphas, sweep) -> None:
    """Figs. 6.4 (operative range), 6.5 (alpha sweep), 6.6-6.7 (torque and force)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    M = ab.sizing_map(p) * p.stroke
    corners = np.array([M @ np.array(c) for c in
                        [(-1, -1, 1), (1, -1, 1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1)]])
    fig, ax = plt.subplots()
    ax.plot(-corners[:, 0], corners[:, 1], "k-", label="feasible set (eq. 6.56)")
    rect = np.array([(-2.2, -4.5), (2.2, -4.5), (2.2, 4.5), (-2.2, 4.5), (-2.2, -4.5)])
    ax.plot(rect[:, 0], rect[:, 1], "r-", label=r"$\Omega_\Delta$")
    ax.set(xlabel=r"$\Delta S_1$ [kg m]", ylabel=r"$\Delta J_{13}$ [kg m$^2$]")
    ax.legend()
    fig.savefig(out / "fig_6_4_operative_range.png", dpi=120)
    fig, ax = plt.subplots()
    ax.loglog(alphas, sweep[:, 0], "o-", label="|f| [N]")
    ax.loglog(alphas, sweep[:, 1], "s-", label="|tau| [Nm]")
    ax.axhline(0.07, color="C0", ls=":")
    ax.axhline(0.2, color="C1", ls=":")
    ax.set(xlabel=r"$\alpha$", title="Worst-case suppression (eq. 5.48)")
    ax.legend()
    fig.savefig(out / "fig_6_5_alpha.png", dpi=120)
    for ch, name, fig_no in ((1, "Torque [Nm]", "6_6_torque"), (0, "Force [N]", "6_7_force")):
        fig, ax = plt.subplots()
        ax.plot(res.t, res.y[:, ch], lw=0.6)
        ax.set(xlabel="t [s]", ylabel=name, title="Nominal case")
        fig.savefig(out / f"fig_{fig_no}.png", dpi=120)
    plt.close("all")
    print(f"figures written to {out}/")


if __name__ == "__main__":
    raise SystemExit(main())

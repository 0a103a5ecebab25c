"""Ch. 7 study on the synthetic helicopter: HC vs D-HC vs PD-HC with a mast vibration absorber.

Usage::

    python studies/ch7_acsr.py [--out DIR] [--no-plots] [--t-end 30]

Prints and plots: closed-loop MVA eigenvalues vs the update time for HC and D-HC
(Figs. 7.7-7.8) and the Delta t below which standard HC is unstable; steady-state
attenuation and control norms vs w for HC and vs w_2 for PD-HC (Figs. 7.9-7.11); a
transient run with HC (Delta t = 1.5 s, 2 s, and one below the limit) and D-HC
(Delta t = 0.5 s) (Figs. 7.12-7.14). The model is a documented stand-in (docs/harmonic.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from studies.harmonic import acsr, acsr_sim


def critical_dt(p: acsr.AcsrParams, K: np.ndarray, lo: float = 0.05, hi: float = 5.0
                ) -> float | None:
    """Largest Delta t in [lo, hi] at which an MVA eigenvalue has a positive real part."""
    dts = np.geomspace(hi, lo, 120)
    re = acsr.track_mva_eigs(p, K, dts).real.max(axis=1)
    if not (re > 0).any():
        return None
    i = int(np.argmax(re > 0))
    if i == 0:
        return hi
    a, b = dts[i - 1], dts[i]  # stable at a, unstable at b (a > b)
    for _ in range(30):
        mid = np.sqrt(a * b)
        grid = np.concatenate([dts[:i], [mid]])
        if acsr.track_mva_eigs(p, K, grid).real.max(axis=1)[-1] > 0:
            b = mid
        else:
            a = mid
    return float(a)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/studies/ch7_acsr"),
                    help="directory for PNG figures (default: %(default)s)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--t-end", type=float, default=30.0, help="transient length [s]")
    args = ap.parse_args(argv)
    np.set_printoptions(precision=3, suppress=True)

    p = acsr.AcsrParams()
    T_u, T_d, T_b = acsr.t_matrices(p)
    Pi, r = acsr.decoupling_projector(T_u, T_b)
    D = acsr.disturbance(p)
    print(f"Stand-in: N/rev = {p.omega_N:.1f} rad/s; airframe modes at "
          f"{p.mode_ratios} x N/rev, zeta = {p.zeta}; MVA m = {p.m_mva}, "
          f"zeta = {p.zeta_mva}, tuned at N/rev; 10 sensors, 4 struts, 3 hub forces")
    print(f"open-loop MVA eigenvalues: {acsr.open_loop_mva_eigs(p)}")
    print(f"T_u {T_u.shape}; rank(T_u - T_u_bar) = r = {r}; rank(Pi) = {T_u.shape[1] - r}; "
          f"||(T_u - T_u_bar) Pi|| = {np.linalg.norm((T_u - T_b) @ Pi):.1e}")

    w = 1e-2  # Section 7.4.1
    K_hc = acsr.gain("HC", T_u, Pi, w=w)
    K_d = acsr.gain("D-HC", T_u, Pi, w=w)
    dts = np.geomspace(5.0, 0.1, 80)
    e_hc = acsr.track_mva_eigs(p, K_hc, dts)
    e_d = acsr.track_mva_eigs(p, K_d, dts)
    dt_c = critical_dt(p, K_hc)
    dt_cd = critical_dt(p, K_d)
    print("\nStability (Section 7.4.1, w = 1e-2, Delta t from 5 s to 0.1 s):")
    print(f"  standard HC: MVA eigenvalues cross the imaginary axis at Delta t = "
          f"{dt_c if dt_c is None else round(dt_c, 3)} s   | thesis: 1.4 s")
    print(f"  D-HC: MVA eigenvalues unstable below "
          f"{dt_cd if dt_cd is None else round(dt_cd, 3)} s; max Re over the sweep = "
          f"{e_d.real.max():.3f} 1/s (HC: {e_hc.real.max():.3f})")
    for name, K in (("HC", K_hc), ("D-HC", K_d)):
        re = np.array([acsr.max_real_eig(p, K, dt) for dt in dts])
        bad = dts[re > 1e-9]
        print(f"  {name}: whole closed loop stable for Delta t >= "
              f"{(bad.max() if bad.size else 0.0):.3f} s (any mode, not only the MVA)")

    print("\nSteady state (Section 7.4.2): attenuation 1 - ||Y||/||Y_bar||, norms / ||U(w=0)||")
    U0 = acsr.steady_state(acsr.gain("HC", T_u, Pi, w=0.0), T_u, T_d, D, Pi)["U"]
    ws = np.concatenate([[0.0], np.logspace(-4, 2, 13)])
    hc_rows = [acsr.steady_state(acsr.gain("HC", T_u, Pi, w=x), T_u, T_d, D, Pi) for x in ws]
    pd_rows = [acsr.steady_state(acsr.gain("PD-HC", T_u, Pi, w1=0.0, w2=x), T_u, T_d, D, Pi)
               for x in ws]
    dhc = acsr.steady_state(acsr.gain("D-HC", T_u, Pi, w=0.0), T_u, T_d, D, Pi)
    print(f"{'w or w2':>10s} | {'HC att':>7s} {'|U|':>6s} {'|Upar|':>6s} {'|Uperp|':>7s} | "
          f"{'PD att':>7s} {'|U|':>6s} {'|Upar|':>6s} {'|Uperp|':>7s}")
    for x, h, q in zip(ws, hc_rows, pd_rows, strict=True):
        print(f"{x:10.1e} | {h['attenuation']:7.3f} {h['U'] / U0:6.3f} {h['U_par'] / U0:6.3f} "
              f"{h['U_perp'] / U0:7.3f} | {q['attenuation']:7.3f} {q['U'] / U0:6.3f} "
              f"{q['U_par'] / U0:6.3f} {q['U_perp'] / U0:7.3f}")
    print(f"HC (w = 0): {100 * hc_rows[0]['attenuation']:.1f}%  vs  D-HC: "
          f"{100 * dhc['attenuation']:.1f}%   | thesis: 94% vs 70%")

    print("\nTransient (Section 7.4.3): control on at 5 s; sensor 1 amplitude / no-control")
    period = 2 * np.pi / p.omega_N
    runs = {"HC dt=1.5": (K_hc, 1.5), "HC dt=2.0": (K_hc, 2.0), "D-HC dt=0.5": (K_d, 0.5)}
    if dt_c is not None:
        runs[f"HC dt={0.7 * dt_c:.2f}"] = (K_hc, 0.7 * dt_c)
    base = acsr_sim.simulate(p, None, 1.0, t_end=args.t_end)
    amp0 = np.hypot(base.Y_per[-1, 0], base.Y_per[-1, 10])
    res = {}
    for name, (K, dt) in runs.items():
        tr = acsr_sim.simulate(p, K, dt, t_end=args.t_end)
        res[name] = tr
        a = np.hypot(tr.Y_per[:, 0], tr.Y_per[:, 10]) / amp0
        last = np.linalg.norm(tr.Y_per[-1]) / np.linalg.norm(base.Y_per[-1])
        print(f"  {name:12s} (updates every {round(dt / period)} periods): sensor-1 amplitude "
              f"at t_end {a[-1]:.3f}, max after 5 s {a[tr.t_per > 5].max():.3f}; "
              f"all sensors 1 - ||Y||/||Y_bar|| = {1 - last:.3f}")
    if not args.no_plots:
        plots(args.out, dts, e_hc, e_d, ws, hc_rows, pd_rows, dhc, U0, base, res, amp0)
    return 0


def plots(out, dts, e_hc, e_d, ws, hc_rows, pd_rows, dhc, U0, base, res, amp0) -> None:
    """Figs. 7.7-7.14."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    for e, name, fig_no in ((e_hc, "standard HC", "7_7"), (e_d, "D-HC", "7_8")):
        fig, ax = plt.subplots()
        for j in range(e.shape[1]):
            sc = ax.scatter(e[:, j].real, e[:, j].imag, c=dts, cmap="viridis", s=10)
        ax.axvline(0, color="k", lw=0.5)
        fig.colorbar(sc, label=r"$\Delta t$ [s]")
        ax.set(xlabel="Re [1/s]", ylabel="Im [rad/s]", title=f"MVA eigenvalues, {name}")
        fig.savefig(out / f"fig_{fig_no}_eigs.png", dpi=120)
    xs = np.where(ws == 0, ws[1] / 10, ws)
    for rows, name, fig_no in ((hc_rows, "w (HC)", "7_9"), (pd_rows, "w2 (PD-HC)", "7_10")):
        fig, ax = plt.subplots()
        for key in ("U", "U_par", "U_perp"):
            ax.semilogx(xs, [r[key] / U0 for r in rows], "o-", label=key)
        ax.set(xlabel=name, ylabel="norm / ||U(w=0)||")
        ax.legend()
        fig.savefig(out / f"fig_{fig_no}_control.png", dpi=120)
    fig, ax = plt.subplots()
    ax.semilogx(xs, [r["attenuation"] for r in hc_rows], "o-", label="HC vs w")
    ax.semilogx(xs, [r["attenuation"] for r in pd_rows], "s-", label="PD-HC vs w2")
    ax.axhline(dhc["attenuation"], color="k", ls=":", label="D-HC")
    ax.set(xlabel="LQ weight", ylabel="1 - ||Y||/||Y_bar||")
    ax.legend()
    fig.savefig(out / "fig_7_11_attenuation.png", dpi=120)
    for key, ylabel, fig_no in (("amp", "amplitude", "7_12"), ("c", "cosine", "7_13"),
                                ("s", "sine", "7_14")):
        fig, ax = plt.subplots()
        for name, tr in res.items():
            if key == "amp":
                v = np.hypot(tr.Y_per[:, 0], tr.Y_per[:, 10])
            else:
                v = tr.Y_per[:, 0 if key == "c" else 10]
            ax.plot(tr.t_per, v / amp0, lw=0.8, label=name)
        ax.set(xlabel="t [s]", ylabel=f"sensor 1 {ylabel} (scaled)")
        ax.legend()
        fig.savefig(out / f"fig_{fig_no}_transient.png", dpi=120)
    plt.close("all")
    print(f"figures written to {out}/")


if __name__ == "__main__":
    raise SystemExit(main())

"""Time one S-ILC update (N = 200 ... 3,200; two axes; free and constrained), O(N) banded
solver against the dense reference, with the fitted exponent; and the Table 9.2 Monte Carlo.

Model: eq. (9.12) with its 0.25 s delay at t_ILC = 0.05 s; Y_d the eight-shape eq. (9.13)
(x, y), first update from U_0 = Y_d with a disturbance; acceleration bounds +-3 m/s^2 (about
90 % of the rows at a bound: a hard case) and +-10 m/s^2; ``#bound`` counts rows at a bound.
Times are medians of ``--repeats`` calls of ``SmootherILC.update`` after construction
(construction, i.e. factorisations and the Schur complement of the active-set method, and
the first update are reported together as ``setup_s``).
``update_s`` is a cold update (no remembered active set; ``update_cpu_s`` its process CPU
time, the figure to trust on a loaded machine), ``warm_update_s`` one that starts
from the previous update's active set (what consecutive ILC iterations do).
``banded`` is the default O(N) solver (:mod:`gcs.learning.qp_banded`), ``active_set`` the
dense reference (run up to ``--dense-max-n``); ``max|dU|`` is the largest difference of the
banded U_{j+1} from the dense one [m]; the exponent p of ``time ~ N^p`` is a least-squares fit
in log-log over the sizes.

    python benchmarks/ilc_speed.py             # everything, JSON at the end
    python benchmarks/ilc_speed.py --skip-mc   # updates only
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# one BLAS thread: predictable on a shared 2-core machine; the Monte Carlo uses processes
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import control  # noqa: E402
import numpy as np  # noqa: E402

from gcs.learning import AccelBounds, SmootherILC, lift_continuous  # noqa: E402

G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])


def _case(N: int, n_axes: int):
    model = lift_continuous(G912, 0.05, N, delay=0.25, n_axes=n_axes)
    t = model.output_times()
    Yd = np.column_stack([0.5 * np.sin(np.pi * t), np.cos(0.5 * np.pi * t)])[:, :n_axes]
    D = 0.05 * np.column_stack([np.sin(0.7 * t), np.cos(0.3 * t)])[:, :n_axes]
    U = Yd.copy()
    rng = np.random.default_rng(0)
    Y = model.apply(U) + D + 0.002 * rng.standard_normal(Yd.shape)
    if n_axes == 1:
        Yd, U, Y = Yd[:, 0], U[:, 0], Y[:, 0]
    return model, U, Y, Yd


def time_update(N: int, n_axes: int, bounds, solver: str, repeats: int) -> dict:
    model, U, Y, Yd = _case(N, n_axes)
    t0 = time.perf_counter()
    ilc = SmootherILC(model, bounds=bounds, solver=solver)
    step = ilc.update(U, Y, Yd)  # first call: builds cvxpy problem / Schur complement
    setup = time.perf_counter() - t0
    cold, warm, cpu = [], [], []
    for _ in range(repeats):
        ilc.qilc.forget_warm_start()  # cold: no active set from a previous update
        t0, c0 = time.perf_counter(), time.process_time()
        step = ilc.update(U, Y, Yd)
        cold.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        t0 = time.perf_counter()
        step = ilc.update(U, Y, Yd)  # warm: previous active set as the start
        warm.append(time.perf_counter() - t0)
    U_next = np.atleast_2d(step.U_next.T)
    viol = max(ax.violation(U_next[a]) for a, ax in enumerate(ilc.qilc.axes))
    a_max = None if bounds is None else bounds.high
    return {"N": N, "axes": n_axes, "a_max": a_max,
            "mode": "unconstrained" if bounds is None else solver,
            "active": step.constrained, "solvers": list(step.solvers),
            "n_active": 0 if bounds is None else int(sum(
                np.sum(np.abs(np.diff(U_next[a], 2)) >= 0.999 * a_max * 0.05**2)
                for a in range(n_axes))),
            "update_s": float(np.median(cold)), "warm_update_s": float(np.median(warm)),
            "update_cpu_s": float(np.median(cpu)),
            "setup_s": setup, "max_violation": viol, "U_next": U_next}


def exponent(rows: list[dict], key: str = "update_s") -> float:
    """p of ``t ~ N^p`` (least squares in log-log)."""
    N = np.array([r["N"] for r in rows], dtype=float)
    t = np.array([r[key] for r in rows])
    return float(np.polyfit(np.log(N), np.log(t), 1)[0]) if len(rows) > 1 else float("nan")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[200, 400, 800, 1600, 3200])
    ap.add_argument("--axes", type=int, nargs="+", default=[2], choices=[1, 2])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dense-max-n", type=int, default=1600,
                    help="largest N for the dense reference solver (O(N^2.3))")
    ap.add_argument("--cvxpy-max-n", type=int, default=0,
                    help="largest N for the (slow) cvxpy solvers (0: none)")
    ap.add_argument("--skip-mc", action="store_true", help="skip the Table 9.2 Monte Carlo")
    ap.add_argument("--accel", type=float, nargs="+", default=[3.0, 10.0],
                    help="acceleration bounds +-a [m/s^2] (3: ~90%% of rows active, 10: fewer)")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'N':>5} {'axes':>4} {'a_max':>5} {'mode':>14} {'active':>6} {'#bound':>6} "
          f"{'update [s]':>11} {'cpu [s]':>8} {'warm [s]':>9} {'setup [s]':>10} {'viol':>8} "
          f"{'max|dU|':>8}  solvers")
    for N in args.sizes:
        for n_axes in args.axes:
            modes = [(None, "banded")]
            for a in args.accel:
                bounds = AccelBounds(-a, a)
                modes += [(bounds, "banded")]
                if N <= args.dense_max_n:
                    modes += [(bounds, "active_set")]
                if N <= args.cvxpy_max_n and a == args.accel[0]:
                    modes += [(bounds, "cvxpy")]
            ref: dict = {}
            for b, solver in modes:
                r = time_update(N, n_axes, b, solver, args.repeats if solver in (
                    "banded", "active_set") else 1)
                key = None if b is None else b.high
                if solver == "banded":
                    ref[key] = r["U_next"]
                r["max_dU"] = (float(np.max(np.abs(r["U_next"] - ref[key])))
                               if solver != "banded" else None)
                del r["U_next"]
                rows.append(r)
                a_txt = "-" if b is None else f"{b.high:g}"
                du = "-" if r["max_dU"] is None else f"{r['max_dU']:.1e}"
                print(f"{N:>5} {n_axes:>4} {a_txt:>5} {r['mode']:>14} {r['active']!s:>6} "
                      f"{r['n_active']:>6} "
                      f"{r['update_s']:11.4f} {r['update_cpu_s']:8.4f} {r['warm_update_s']:9.4f} "
                      f"{r['setup_s']:10.3f} "
                      f"{r['max_violation']:8.1e} {du:>8}  "
                      f"{','.join(r['solvers'])}", flush=True)
    fits = {}
    print("\nfitted exponent p of update time ~ N^p (cold wall / cold CPU / warm wall):")
    for n_axes in args.axes:
        for a in [None, *args.accel]:
            for mode in ("banded", "active_set", "unconstrained"):
                sel = [r for r in rows if r["axes"] == n_axes and r["a_max"] == a
                       and r["mode"] == mode]
                if len(sel) < 2:
                    continue
                k = f"{mode} axes={n_axes} a_max={a} N={sel[0]['N']}-{sel[-1]['N']}"
                fits[k] = {"cold": exponent(sel), "cold_cpu": exponent(sel, "update_cpu_s"),
                           "warm": exponent(sel, "warm_update_s")}
                print(f"  {k}: {fits[k]['cold']:.2f} / {fits[k]['cold_cpu']:.2f} / "
                      f"{fits[k]['warm']:.2f}")
    du = [r["max_dU"] for r in rows if r["max_dU"] is not None]
    if du:
        print(f"max |dU| banded vs dense over all cases: {max(du):.1e} m")
    out = {"updates": rows, "exponents": fits, "cpu_count": os.cpu_count()}
    if not args.skip_mc:
        from studies.table_9_2 import StudyConfig, run_study

        t0 = time.perf_counter()
        s = run_study(StudyConfig(), 5, plants=100, repeats=10, seed=0, workers=None)
        wall = time.perf_counter() - t0
        out["table_9_2"] = {"wall_s": wall, "workers": os.cpu_count(),
                            "S-ILC": s["S-ILC"], "K-ILC": s["K-ILC"]}
        print(f"\nTable 9.2 Monte Carlo (100 plants x 10 repeats x 31 trials x 2 algorithms, "
              f"{os.cpu_count()} workers): {wall:.1f} s wall")
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()

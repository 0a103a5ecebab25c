"""The summary of a ``gcs sweep``: e_pos per trial over the runs, convergence, worst cases.

:func:`summarize` is a pure function of the runs' results (:func:`gcs.sweep.run_one`);
:func:`write_report` also writes ``summary.json``, ``report.md`` and ``sweep.png`` /
``sweep.svg`` into the sweep directory.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

N_WORST = 3


def final_e_pos(r: dict[str, Any], trials: int) -> float:
    """e_pos of the last planned trial [m]; NaN if the run stopped before it."""
    e = r.get("e_pos") or []
    return float(e[trials - 1]) if len(e) >= trials and r.get("status") == "ok" else math.nan


def describe(r: dict[str, Any]) -> str:
    """``run 007 (seed 7): mass x1.12, inertia x(0.9, 1.0, 1.1), wind 0.8 m/s, ...``."""
    b = r.get("body", {})
    parts = [f"{k} x{v:.3f}" for k, v in b.items() if not isinstance(v, list | tuple)]
    if "inertia" in b:
        parts.append("inertia x(" + ", ".join(f"{v:.2f}" for v in b["inertia"]) + ")")
    wn, we = r.get("wind", (0.0, 0.0))
    if wn or we:
        parts.append(f"wind {math.hypot(wn, we):.2f} m/s (N {wn:+.2f}, E {we:+.2f})")
    if r.get("mocap_noise") is not None:
        parts.append(f"mocap std {1000 * r['mocap_noise']:.2f} mm")
    return f"run {r['index']:03d} (seed {r['seed']}): " + (", ".join(parts) or "nominal")


def summarize(results: list[dict[str, Any]], trials: int, converged_below: float,
              wall_seconds: float, cpu_seconds: float | None = None,
              batch: bool = False) -> dict[str, Any]:
    """Per-trial median and 5-95 % of e_pos, fraction converged, the worst runs."""
    per_trial = []
    for j in range(trials):
        e = np.array([r["e_pos"][j] for r in results if len(r.get("e_pos") or []) > j])
        row: dict[str, Any] = {"j": j, "n": int(e.size)}
        if e.size:
            row |= {"median": float(np.median(e)), "p5": float(np.percentile(e, 5)),
                    "p95": float(np.percentile(e, 95)), "min": float(e.min()),
                    "max": float(e.max())}
        per_trial.append(row)
    final = np.array([final_e_pos(r, trials) for r in results])
    converged = np.nan_to_num(final, nan=np.inf) < converged_below
    order = np.argsort(-np.nan_to_num(final, nan=np.inf), kind="stable")
    worst = [{"run": describe(results[k]), "index": results[k]["index"],
              "final_e_pos": None if math.isnan(final[k]) else float(final[k]),
              "status": results[k]["status"], "mcap": results[k].get("mcap")}
             for k in order[:N_WORST]]
    sim = float(sum(r.get("sim_seconds", 0.0) for r in results))
    settle = [e for r in results for e in r.get("settle_error") or []]
    return {"runs": len(results), "trials": trials, "converged_below": converged_below,
            "per_trial": per_trial, "final_e_pos": [None if math.isnan(x) else float(x)
                                                    for x in final],
            "converged": int(converged.sum()),
            "fraction_converged": float(converged.mean()) if len(results) else math.nan,
            "stopped_early": int(sum(r["status"] != "ok" for r in results)),
            "worst": worst, "wall_seconds": wall_seconds, "cpu_seconds": cpu_seconds,
            "runner": "batch" if batch else "arena", "sim_seconds": sim,
            "max_settle_error": max(settle) if settle else None,
            "vehicle_seconds_per_wall_second": sim / wall_seconds if wall_seconds > 0
            else math.nan}


def format_summary(s: dict[str, Any]) -> str:
    """The summary table printed by ``gcs sweep`` (and in report.md)."""
    lines = [f"{'trial j':>7} {'runs':>5} {'median [cm]':>12} {'5 % [cm]':>9} "
             f"{'95 % [cm]':>10} {'max [cm]':>9}"]
    for r in s["per_trial"]:
        if r["n"]:
            lines.append(f"{r['j']:>7} {r['n']:>5} {100 * r['median']:>12.2f} "
                         f"{100 * r['p5']:>9.2f} {100 * r['p95']:>10.2f} {100 * r['max']:>9.2f}")
        else:
            lines.append(f"{r['j']:>7} {0:>5} {'-':>12}")
    lines.append(f"converged (last e_pos < {100 * s['converged_below']:g} cm): "
                 f"{s['converged']}/{s['runs']} = {100 * s['fraction_converged']:.1f} %; "
                 f"stopped early: {s['stopped_early']}")
    cpu = "" if s.get("cpu_seconds") is None else f" (CPU {s['cpu_seconds']:.1f} s)"
    lines.append(f"wall {s['wall_seconds']:.1f} s{cpu}, {s['sim_seconds']:.0f} vehicle-seconds, "
                 f"{s['vehicle_seconds_per_wall_second']:.2f} vehicle-s per wall-s")
    if s.get("runner") == "batch":
        lines.append("runner: BATCHED TRACKING-ONLY (gcs sweep --batch: no take-off, FCC, "
                     "MAVLink or mocap transport)")
        if s.get("max_settle_error") is not None:
            lines.append(f"largest horizontal offset at a trial start: "
                         f"{100 * s['max_settle_error']:.2f} cm (after a fixed hover)")
    lines.append("worst runs:")
    for w in s["worst"]:
        e = "-" if w["final_e_pos"] is None else f"{100 * w['final_e_pos']:.2f} cm"
        st = "" if w["status"] == "ok" else f" [{w['status'][:100]}]"
        lines.append(f"  {e:>9}  {w['run']}{st}")
    return "\n".join(lines)


def plot(path: Path, results: list[dict[str, Any]], s: dict[str, Any], title: str) -> None:
    """e_pos per trial (every run, median, 5-95 % band) and the last e_pos against each
    drawn perturbation; PNG and SVG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 7.5), constrained_layout=True)
    gs = fig.add_gridspec(2, 6, height_ratios=(1.4, 1.0))
    ax = fig.add_subplot(gs[0, :])
    for r in results:
        e = r.get("e_pos") or []
        if e:
            ax.semilogy(range(len(e)), 100 * np.array(e), color="0.7", lw=0.7)
    rows = [r for r in s["per_trial"] if r["n"]]
    j = [r["j"] for r in rows]
    ax.fill_between(j, [100 * r["p5"] for r in rows], [100 * r["p95"] for r in rows],
                    alpha=0.3, label="5-95 %")
    ax.semilogy(j, [100 * r["median"] for r in rows], "o-", lw=2, label="median")
    ax.axhline(100 * s["converged_below"], ls="--", color="k", lw=0.8,
               label=f"{100 * s['converged_below']:g} cm")
    ax.set(xlabel="trial j", ylabel="e_pos [cm]", xticks=range(s["trials"]),
           title=f"{title}: {s['runs']} runs, {s['converged']} converged")
    ax.legend()
    final = np.array([np.nan if v is None else 100 * v for v in s["final_e_pos"]])
    cols = {"mass": lambda r: r["body"].get("mass"),
            "inertia (mean)": lambda r: (float(np.mean(r["body"]["inertia"]))
                                         if "inertia" in r["body"] else None),
            "k_f": lambda r: r["body"].get("k_f"), "c_drag": lambda r: r["body"].get("c_drag"),
            "wind [m/s]": lambda r: math.hypot(*r["wind"]) if any(r["wind"]) else None,
            "mocap std [mm]": lambda r: (None if r.get("mocap_noise") is None
                                         else 1000 * r["mocap_noise"])}
    for k, (name, get) in enumerate(cols.items()):
        a = fig.add_subplot(gs[1, k])
        x = np.array([np.nan if get(r) is None else get(r) for r in results], float)
        a.semilogy(x, final, ".")
        a.axhline(100 * s["converged_below"], ls="--", color="k", lw=0.8)
        a.set(xlabel=name, ylabel="last e_pos [cm]" if k == 0 else None)
    from matplotlib.ticker import FormatStrFormatter

    for a in fig.axes:  # plain numbers on the log axes (not 6 x 10^0)
        a.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        a.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
    fig.savefig(path.with_suffix(".png"), dpi=130)
    fig.savefig(path.with_suffix(".svg"))
    plt.close(fig)


def write_report(sweep_dir: Path, name: str, cfg, results: list[dict[str, Any]],
                 wall_seconds: float, cpu_seconds: float | None = None,
                 batch: bool = False) -> dict[str, Any]:
    """summary.json, report.md and sweep.png / .svg in ``sweep_dir``; returns the summary."""
    s = summarize(results, cfg.trials, cfg.converged_below, wall_seconds, cpu_seconds, batch)
    s["mission"] = name
    s["perturb"] = {k: list(v) for k, v in cfg.perturb.items()}
    s["seed"] = cfg.seed
    (sweep_dir / "summary.json").write_text(json.dumps(s, indent=1))
    (sweep_dir / "results.json").write_text(json.dumps(results, indent=1))
    plot(sweep_dir / "sweep", results, s, name + (" (batched, tracking only)" if batch else ""))
    runner = ""
    if batch:
        from gcs.sweep_batch import OMITS

        runner = ("**Runner: the BATCHED TRACKING-ONLY runner** (`gcs sweep --batch`, "
                  f"`gcs/batch_runner.py`), not the full in-process arena. It omits {OMITS}. "
                  f"Wall time {wall_seconds:.1f} s.\n\n")
    ranges = "\n".join(f"| {k} | {v[0]:g} | {v[1]:g} |" for k, v in cfg.perturb.items())
    (sweep_dir / "report.md").write_text(
        f"# Sweep of `{name}`\n\n{runner}{s['runs']} runs x {s['trials']} trials, draws seeded "
        f"{cfg.seed}.\n\n| perturbation | low | high |\n| --- | --- | --- |\n{ranges}\n\n"
        f"```\n{format_summary(s)}\n```\n\n![sweep](sweep.png)\n\nOne MCAP per run: "
        f"`run_NNN/run.mcap`; per-run numbers in `results.json`.\n")
    return s


__all__ = ["describe", "final_e_pos", "format_summary", "plot", "summarize", "write_report"]

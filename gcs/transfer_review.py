"""Tables 10.3/10.4, PNG plots and ``report.md`` of a transfer mission, from its MCAP
alone (the iteration records with tags ``case``, ``vehicle``, ``controller``, ``map``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

THESIS_TABLE_10_3 = [0.7675, 0.0902, 0.0296]  # e_pos [m], source S-ILC, j = 0, 1, 2
THESIS_TABLE_10_4 = {"no_tl": 0.7244, "nominal": 0.0814, "uncertain": 0.0989}  # first trial
THESIS_MAPS = {"nominal": ((0.14, 1.79, 1.79, 1.0), (0.15, 1.66, 1.78, 1.0)),  # eq. (10.14)
               "uncertain": ((0.50, 1.34, 1.60, 1.0), (0.49, 1.35, 1.50, 1.0))}  # (10.15)
CASE_LABEL = {"source": "source S-ILC", "no_tl": "No TL", "nominal": "TL with M_nom(s)",
              "uncertain": "TL with M_unc(s)"}


def fmt_coefficients(c) -> str:
    return "[" + " ".join(f"{x:.3g}" for x in c) + "]"


def _records(path: Path) -> dict[str, list[dict]]:
    from gcs.flightlog import read_iterations

    out: dict[str, list[dict]] = {}
    for r in read_iterations(path):
        if r.get("phase") == "stop" and "case" in r and "U_j" in r:
            out.setdefault(r["case"], []).append(r)
    for recs in out.values():
        recs.sort(key=lambda r: r["j"])
    if "source" not in out:
        raise ValueError(f"{path}: no transfer-mission iteration records")
    return out


def format_tables(recs: dict[str, list[dict]]) -> str:
    src = recs["source"]
    e = [r["e_pos"] for r in src]
    lines = [f"Table 10.3 - S-ILC on the source ({src[0]['vehicle']}, {src[0]['controller']})",
             "  j   e_pos [m]  e_j/e_0 [%]  |e_j-e_j-1|/e_j-1 [%]  thesis e_pos [m]  thesis [%]"]
    for i, ej in enumerate(e):
        ch = "-" if i == 0 else f"{100 * abs(ej - e[i - 1]) / e[i - 1]:.2f}"
        th = THESIS_TABLE_10_3[i] if i < len(THESIS_TABLE_10_3) else None
        ths = "-" if th is None else f"{th:.4f}"
        thr = "-" if th is None else f"{100 * th / THESIS_TABLE_10_3[0]:.2f}"
        lines.append(f"  {i:<3d} {ej:9.4f}  {100 * ej / e[0]:11.2f}  {ch:>21s}  {ths:>16s}  "
                     f"{thr:>10s}")
    cases = [c for c in ("no_tl", "nominal", "uncertain") if c in recs]
    base = recs["no_tl"][0]["e_pos"] if "no_tl" in recs else math.nan
    veh = recs[cases[0]][0]["vehicle"] if cases else "?"
    lines += ["", f"Table 10.4 - first trial on the target ({veh}, "
                  f"{recs[cases[0]][0]['controller'] if cases else '?'})",
              "  case                e_pos [m]  e/e_NoTL [%]  thesis e_pos [m]  thesis [%]"
              "  | e_pos per trial j = 0.. [m]"]
    for c in cases:
        ec = [r["e_pos"] for r in recs[c]]
        th = THESIS_TABLE_10_4[c]
        lines.append(f"  {CASE_LABEL[c]:18s} {ec[0]:9.4f}  {100 * ec[0] / base:12.1f}  "
                     f"{th:16.4f}  {100 * th / THESIS_TABLE_10_4['no_tl']:10.1f}  | "
                     + " ".join(f"{x:.4f}" for x in ec))
    for c in cases:
        mp = recs[c][0].get("map")
        if mp:
            f = fmt_coefficients
            lines.append(f"  M_{c[:3]}: num {f(mp['num'])} / den {f(mp['den'])}, "
                         f"||W(G1 - G2 M)||_inf = {mp['norm']:.4f} ({mp['n_models']} models); "
                         f"thesis {f(THESIS_MAPS[c][0])} / {f(THESIS_MAPS[c][1])}")
    return "\n".join(lines)


def _plots(recs: dict[str, list[dict]], out: Path, stamp: str = "") -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    cases = [c for c in ("no_tl", "nominal", "uncertain") if c in recs]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy([r["j"] for r in recs["source"]], [r["e_pos"] for r in recs["source"]], "o-",
                label="source (this run)")
    ax.semilogy(range(3), THESIS_TABLE_10_3, "s--", label="source, thesis Table 10.3")
    for c in cases:
        ax.semilogy([r["j"] for r in recs[c]], [r["e_pos"] for r in recs[c]], "o-",
                    label=f"target: {CASE_LABEL[c]}")
    ax.set_xlabel("iteration j")
    ax.set_ylabel("e_pos [m]")
    ax.legend(fontsize=8)
    paths.append(_save(plt, fig, out / "transfer_e_pos.png", stamp))
    Y_d = np.asarray(recs["source"][0]["Y_d"])
    t = (recs["source"][0]["shift"] + np.arange(len(Y_d))) * recs["source"][0]["t_ilc"]
    for axis, name in ((0, "north"), (1, "east")):  # thesis Figs. 10.10 / 10.11
        fig, ax = plt.subplots(figsize=(9, 4))
        ax.plot(t, Y_d[:, axis], "k--", lw=2, label="reference")
        for c in cases:
            ax.plot(t, np.asarray(recs[c][0]["Y_j"])[:, axis], label=CASE_LABEL[c])
        ax.set_xlabel("time from the trial start [s]")
        ax.set_ylabel(f"{name.capitalize()} [m]")
        ax.set_title(f"Target, first trial: {name} position with and without TL")
        ax.legend(fontsize=8)
        paths.append(_save(plt, fig, out / f"transfer_{name}.png", stamp))
    fig, ax = plt.subplots(figsize=(6, 7))  # thesis Fig. 10.12
    ax.plot(Y_d[:, 1], Y_d[:, 0], "k--", lw=2, label="reference")
    for c in cases:
        Y = np.asarray(recs[c][0]["Y_j"])
        ax.plot(Y[:, 1], Y[:, 0], label=f"{CASE_LABEL[c]} ({100 * recs[c][0]['e_pos']:.1f} cm)")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal")
    ax.set_title("Target, first trial: eight-shape with and without TL")
    ax.legend(fontsize=8)
    paths.append(_save(plt, fig, out / "transfer_xy.png", stamp))
    return paths


def _save(plt, fig, path: Path, stamp: str = "") -> Path:
    """``path`` (PNG, 150 dpi) and the same figure as SVG, ``stamp`` printed at its foot."""
    from gcs.review_plots import DPI

    fig.text(0.01, 0.005, stamp, fontsize=7, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=DPI)
    fig.savefig(path.with_suffix(".svg"))
    plt.close(fig)
    return path


def _stamp(path: Path, recs: dict[str, list[dict]]) -> str:
    """Run id, vehicles and seed for the figures' foot."""
    from gcs.flightlog import read_log

    run = read_log(path, topics=set()).metadata.get("run", {})
    src = recs["source"][0]
    tgt = next((recs[c][0] for c in ("no_tl", "nominal", "uncertain") if c in recs), None)
    veh = f"{src.get('vehicle', '?')} ({src.get('controller', '?')})"
    if tgt is not None:
        veh += f" -> {tgt.get('vehicle', '?')} ({tgt.get('controller', '?')})"
    return f"run {path.parent.name or path.stem} | {veh} | seed {run.get('seed', '?')}"


def review_transfer(path: str | Path, out_dir: str | Path | None = None,
                    where: str = "in-process arena (sim time)") -> tuple[str, Path]:
    """Tables 10.3/10.4 (with the thesis values), plots and ``report.md`` from the log."""
    path = Path(path)
    out = Path(out_dir) if out_dir else path.parent
    out.mkdir(parents=True, exist_ok=True)
    recs = _records(path)
    text = format_tables(recs)
    stamp = _stamp(path, recs)
    pngs = _plots(recs, out, stamp)
    name = recs["source"][0]["mission"].split("/")[0]
    lines = [f"# Transfer mission `{name}` (thesis §10.4, Algorithm 4)", "",
             f"`{stamp}`; log `{path.name}`; t_ILC = {recs['source'][0]['t_ilc']} s; "
             f"{where}.", "", "```", text, "```", ""]
    lines += [f"![{p.stem}]({p.name})" for p in pngs]
    lines += ["", "Vector versions: " + " · ".join(f"[{p.stem}.svg]({p.stem}.svg)"
                                                 for p in pngs) + "."]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return text, report


__all__ = ["CASE_LABEL", "THESIS_MAPS", "THESIS_TABLE_10_3", "THESIS_TABLE_10_4",
           "format_tables", "review_transfer"]

"""``gcs review RUN.mcap``: the per-iteration table of thesis Table 9.4, plots and a report.

Prints e_pos (eq. 9.11), e_pos,j / e_pos,0 and the change from the previous iteration for
every trial, saves PNG plots next to the log (the xy eight-shape of every iteration with
the reference, the North position against time, e_pos against the iteration) and writes
``report.md`` in the run directory.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gcs.flightlog import LogError  # noqa: E402
from gcs.learn import load_trials  # noqa: E402
from gcs.learning import relative_indicators  # noqa: E402
from learnfly.records import IterationRecord  # noqa: E402

THESIS_TABLE_9_4 = {  # e_pos [m] per iteration, thesis Table 9.4
    "s-ilc": [0.422, 0.040, 0.018],
    "k-ilc": [0.422, 0.072, 0.050, 0.044],
}


def table(records: list[IterationRecord]) -> list[dict]:
    """Table 9.4 rows: j, e_pos (m), e_j / e_0 and |e_j - e_j-1| / e_j-1 (%), update (s)."""
    e = np.array([r.e_pos for r in records])
    ind = relative_indicators(e)
    return [{"j": r.j, "e_pos": float(ind["e_pos"][i]),
             "rel_to_first": float(ind["rel_to_first"][i]),
             "rel_change": float(ind["rel_change"][i]),
             "update_seconds": r.update_seconds} for i, r in enumerate(records)]


def format_table(rows: list[dict], algorithm: str) -> str:
    """The rows as text, beside the thesis values of Table 9.4 for ``algorithm``."""
    thesis = THESIS_TABLE_9_4.get(algorithm, [])
    lines = [f"Learning performance ({algorithm}), thesis Table 9.4 format",
             "  j   e_pos [m]  e_j/e_0 [%]  |e_j-e_j-1|/e_j-1 [%]  update [ms]  thesis e_pos [m]"]
    for row in rows:
        change = "-" if np.isnan(row["rel_change"]) else f"{row['rel_change']:.2f}"
        u = row["update_seconds"]
        upd = "-" if u is None or math.isnan(u) else f"{1000 * u:.1f}"
        th = f"{thesis[row['j']]:.3f}" if row["j"] < len(thesis) else "-"
        lines.append(f"  {row['j']:<3d} {row['e_pos']:9.4f}  {row['rel_to_first']:11.2f}  "
                     f"{change:>21s}  {upd:>11s}  {th:>16s}")
    return "\n".join(lines)


def plots(records: list[IterationRecord], out_dir: Path) -> list[Path]:
    """xy.png, north.png and e_pos.png in ``out_dir``; their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    t_ilc = records[0].t_ilc
    Y_d = records[0].Y_d
    fig, ax = plt.subplots(figsize=(6, 7))
    ax.plot(Y_d[:, 1], Y_d[:, 0], "k--", lw=2, label="reference")
    for r in records:
        ax.plot(r.Y_j[:, 1], r.Y_j[:, 0], label=f"j = {r.j} (e_pos {100 * r.e_pos:.1f} cm)")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal")
    ax.set_title("Eight-shape per iteration (measured by the mocap)")
    ax.legend(fontsize=8)
    paths.append(out_dir / "xy.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 4))
    t = (records[0].shift + np.arange(len(Y_d))) * t_ilc
    ax.plot(t, Y_d[:, 0], "k--", lw=2, label="reference x_d")
    for r in records:
        ax.plot(t, r.Y_j[:, 0], label=f"j = {r.j}")
    last = records[-1]
    ax.plot(np.arange(len(last.U_j)) * t_ilc, last.U_j[:, 0], ":",
            label=f"set-point U_{last.j} (North)")
    ax.set_xlabel("time from the trial start [s]")
    ax.set_ylabel("North [m]")
    ax.set_title("North position against time (thesis Fig. 9.9)")
    ax.legend(fontsize=8)
    paths.append(out_dir / "north.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    js = [r.j for r in records]
    ax.semilogy(js, [r.e_pos for r in records], "o-", label="this run")
    thesis = THESIS_TABLE_9_4.get(records[0].algorithm)
    if thesis:
        ax.semilogy(range(len(thesis)), thesis, "s--", label="thesis Table 9.4")
    ax.set_xlabel("iteration j")
    ax.set_ylabel("e_pos [m]")
    ax.set_xticks(js)
    ax.legend()
    paths.append(out_dir / "e_pos.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return paths


def review(path: str | Path, out_dir: str | Path | None = None) -> tuple[str, Path]:
    """Print-ready table and the path of the written report."""
    path = Path(path)
    records, truncated = load_trials(path)
    shape = records[0].Y_d.shape
    for r in records:
        if r.Y_d.shape != shape or r.t_ilc != records[0].t_ilc:
            raise LogError(f"{path}: /iteration record of trial j = {r.j}: Y_d {r.Y_d.shape} "
                           f"at t_ilc = {r.t_ilc:g} s, trial j = {records[0].j} has {shape} at "
                           f"{records[0].t_ilc:g} s (one reference per run)")
    first = records[0]
    out = Path(out_dir) if out_dir else path.parent
    rows = table(records)
    text = format_table(rows, first.algorithm)
    if truncated:
        text = f"warning: {truncated}; reviewing the {len(records)} complete trial(s)\n{text}"
    pngs = plots(records, out)
    report = out / "report.md"
    lines = [f"# Learning run `{first.mission or path.stem}`", "",
             f"Log: `{path.name}`; algorithm {first.algorithm}, t_ILC = "
             f"{first.t_ilc} s, {len(records)} trials.", "", "```", text, "```", ""]
    lines += [f"![{p.stem}]({p.name})" for p in pngs]
    report.write_text("\n".join(lines) + "\n")
    return text, report

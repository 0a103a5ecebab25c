"""The figures of ``gcs review``: each one as PNG (150 dpi) and SVG, with the run id,
vehicle and seed printed on it.

* ``xy``: the eight-shape of every trial with the reference (East right, North up);
* ``north`` / ``east``: the position against time of every trial with the reference,
  scaled to these tracking curves, and below it, on its own axis, the set-point table
  U_j each trial flew (the ILC moves U_j well past the reference: thesis Fig. 9.9);
* ``error``: the tracking error |Y_j - Y_d| (cm, North-East) against time, per trial;
* ``e_pos``: e_pos (eq. 9.11) per trial, log scale; the thesis values beside it only when
  the run is the thesis' own mission.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from learnfly.records import IterationRecord  # noqa: E402

DPI = 150
FORMATS = ("png", "svg")
_AXES = {"north": (0, "North"), "east": (1, "East")}


def _colors(n: int) -> list:
    cmap = plt.get_cmap("viridis")
    return [cmap(0.85 * i / max(n - 1, 1)) for i in range(n)]


def _save(fig, out_dir: Path, stem: str, stamp: str) -> Path:
    fig.text(0.01, 0.005, stamp, fontsize=7, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    for ext in FORMATS:
        fig.savefig(out_dir / f"{stem}.{ext}", dpi=DPI)
    plt.close(fig)
    return out_dir / f"{stem}.png"


def _times(r: IterationRecord) -> tuple[np.ndarray, np.ndarray]:
    """Output times of Y (the table's samples shifted by the model's delay) and the set-point
    times, from the trial start, s."""
    n = len(r.Y_d)
    return (r.shift + np.arange(n)) * r.t_ilc, np.arange(len(r.U_j)) * r.t_ilc


def xy(records: Sequence[IterationRecord], out_dir: Path, stamp: str) -> Path:
    fig, ax = plt.subplots(figsize=(5.5, 6.5))
    Y_d = records[0].Y_d
    ax.plot(Y_d[:, 1], Y_d[:, 0], "k--", lw=1.8, label="reference $Y_d$")
    for r, c in zip(records, _colors(len(records)), strict=True):
        ax.plot(r.Y_j[:, 1], r.Y_j[:, 0], color=c, lw=1.3,
                label=f"j = {r.j}  (e_pos {100 * r.e_pos:.1f} cm)")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_title("Path per trial (mocap)")
    ax.legend(fontsize=7, loc="best")
    return _save(fig, out_dir, "xy", stamp)


def axis_vs_time(records: Sequence[IterationRecord], name: str, out_dir: Path,
                 stamp: str) -> Path:
    """``north`` or ``east``: tracking on top (scaled to it), set-points U_j below."""
    a, label = _AXES[name]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    t_y, t_u = _times(records[0])
    top.plot(t_y, records[0].Y_d[:, a], "k--", lw=1.8, label="reference")
    colors = _colors(len(records))
    for r, c in zip(records, colors, strict=True):
        ty, tu = _times(r)
        top.plot(ty, r.Y_j[:, a], color=c, lw=1.2, label=f"j = {r.j}")
        bottom.plot(tu, r.U_j[:, a], color=c, lw=1.0, label=f"$U_{{{r.j}}}$")
    curves = np.concatenate([records[0].Y_d[:, a], *[r.Y_j[:, a] for r in records]])
    lo, hi = float(curves.min()), float(curves.max())
    pad = 0.06 * max(hi - lo, 1e-3)
    top.set_ylim(lo - pad, hi + pad)  # the tracking curves fill the axis
    top.set_ylabel(f"{label} [m]")
    top.set_title(f"{label} position against time")
    top.grid(alpha=0.3)
    top.legend(fontsize=7, ncol=2, loc="best")
    bottom.set_ylabel(f"set-point {label} [m]")
    bottom.set_xlabel("time from the trial start [s]")
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=7, ncol=4, loc="best")
    return _save(fig, out_dir, name, stamp)


def error_vs_time(records: Sequence[IterationRecord], out_dir: Path, stamp: str) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for r, c in zip(records, _colors(len(records)), strict=True):
        ty, _ = _times(r)
        err = np.linalg.norm(r.Y_j - r.Y_d, axis=1)
        ax.plot(ty, 100 * err, color=c, lw=1.2, label=f"j = {r.j}")
    ax.set_xlabel("time from the trial start [s]")
    ax.set_ylabel(r"$\|Y_j - Y_d\|$ [cm]")
    ax.set_title("Tracking error against time (North-East)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4)
    return _save(fig, out_dir, "error", stamp)


def e_pos(records: Sequence[IterationRecord], out_dir: Path, stamp: str,
          thesis: Sequence[float] | None) -> Path:
    fig, ax = plt.subplots(figsize=(5, 3.5))
    js = [r.j for r in records]
    ax.semilogy(js, [r.e_pos for r in records], "o-", label="this run")
    if thesis:
        ax.semilogy(range(len(thesis)), thesis, "s--", color="0.4", label="thesis Table 9.4")
    ax.set_xlabel("trial j")
    ax.set_ylabel("e_pos [m]")
    ax.set_xticks(js)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, out_dir, "e_pos", stamp)


def all_figures(records: Sequence[IterationRecord], out_dir: Path, stamp: str,
                thesis: Sequence[float] | None) -> list[Path]:
    """Every figure (PNG and SVG); the PNG paths, in report order."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [xy(records, out_dir, stamp), axis_vs_time(records, "north", out_dir, stamp),
            axis_vs_time(records, "east", out_dir, stamp),
            error_vs_time(records, out_dir, stamp), e_pos(records, out_dir, stamp, thesis)]


__all__ = ["DPI", "FORMATS", "all_figures"]

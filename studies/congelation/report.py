"""Tables and figures for Tables 3.1 / 4.1 (shell code: printing and matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from studies.congelation.metrics import ErrorNorms, single_sided_spectrum  # noqa: E402

__all__ = ["format_table", "ordering_checks", "plot_lines", "plot_spectra"]


def format_table(
    title: str,
    norms: Mapping[str, ErrorNorms],
    thesis: Mapping[str, tuple[float, float]],
) -> str:
    """Table with our ``||e||_2`` (log-sample norm), ``||e||_inf`` next to the thesis'."""
    dt = next(iter(norms.values())).dt_log
    lines = [
        title,
        f"{'':13s} {'||e||_2':>9s} {'thesis':>7s}   {'||e||_inf':>9s} {'thesis':>7s}"
        f"   {'L2 cont.':>9s} {'RMS':>8s}",
    ]
    for name, n in norms.items():
        t2, tinf = thesis[name]
        lines.append(
            f"Controller {name:2s} {n.l2_samples:9.3f} {t2:7.2f}   {n.linf:9.4f} {tinf:7.2f}"
            f"   {n.l2:9.4f} {n.rms:8.5f}"
        )
    lines.append(f"(||e||_2 = sqrt(sum_k |e(t_k)|^2), log step {dt:g} s; "
                 "L2 cont. = sqrt(int |e|^2 dt))")
    return "\n".join(lines)


def ordering_checks(norms: Mapping[str, ErrorNorms]) -> dict[str, bool]:
    """The acceptance orderings: A < C < B on ||e||_2 and A smallest on ||e||_inf."""
    a, b, c = norms["A"], norms["B"], norms["C"]
    return {
        "A<C<B on ||e||_2": a.l2_samples < c.l2_samples < b.l2_samples,
        "A<B,C on ||e||_2": a.l2_samples < min(b.l2_samples, c.l2_samples),
        "A smallest ||e||_inf": a.linf < min(b.linf, c.linf),
    }


def plot_lines(
    path: Path,
    t: NDArray[np.float64],
    series: Mapping[str, NDArray[np.float64]],
    ylabel: str,
    title: str,
    labels: Sequence[str] | None = None,
) -> None:
    """One figure of time histories (each value may be (N,) or (N, k) -> k lines)."""
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for name, y in series.items():
        yy = np.asarray(y)
        if yy.ndim == 1:
            ax.plot(t, yy, label=name, lw=0.9)
        else:
            for j in range(yy.shape[1]):
                lab = f"{name} {labels[j]}" if labels else f"{name}[{j}]"
                ax.plot(t, yy[:, j], label=lab.strip(), lw=0.9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_spectra(
    path: Path, dt: float, series: Mapping[str, NDArray[np.float64]], title: str,
    f_max: float = 5.0,
) -> None:
    """Single-sided amplitude spectra on log axes (Figs. 3.6, 4.5)."""
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for name, u in series.items():
        f, P1 = single_sided_spectrum(u, dt)
        keep = (f > 0) & (f <= f_max)
        ax.loglog(f[keep], P1[keep], label=name, lw=0.9)
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("|P1(f)|")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

"""Reproduce thesis Table 2.2 (hedging vs standard MRAC on the ANT-X 2-DoF rig, §2.5).

Usage::

    python -m studies.table_2_2                       # documented stair + step sweep
    python -m studies.table_2_2 --steps 0.05 --no-figures

The ``antx_2dof`` vehicle (pitch and x only, collective held at hover, M_theta = 3 rad/s)
flies in-process with the Ch. 2 cascade on the x axis only (omega_n = 2.3 rad/s,
zeta = 0.7, Q = I, bounds 0.55 / 0.35, gamma = 100 for both). Same stair as Table 2.1
(``a * [0, 1, 2, 1, 0, -1, -2, -1, 0]``, 5 s holds, ``a = 0.05 m`` documented). Prints peak
and RMS of e^x (eq. 2.28) next to the thesis' experiment, plus standard MRAC at
gamma = 300, and writes Figs. 2.8-2.11-style PNGs for the documented stair.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fcc.adaptive.mrac import MracDesign
from learnfly.parallel import run_map
from studies.table_2_1 import Case, report, run_stair

#: Table 2.2: (peak, RMS) of e^x [m] (experiment on the rig).
THESIS_2_2 = {"hedging": (0.0860, 0.0275), "standard": (0.1211, 0.0428)}


def rig_design(hedging: bool, gamma: float = 100.0) -> MracDesign:
    """§2.5: omega_n = 2.3, zeta = 0.7, Q = I, bounds 0.55 / 0.35."""
    return MracDesign(omega_n=2.3, zeta=0.7, bounds=(0.55, 0.35), gamma=gamma,
                      hedging=hedging)


def cases_2_2(steps, seed: int = 1, noise: bool = True) -> list[Case]:
    out = []
    for a in steps:
        for name, hed, g, th in (("hedging g100", True, 100.0, "hedging"),
                                 ("standard g100", False, 100.0, "standard"),
                                 ("standard g300", False, 300.0, None)):
            out.append(Case(f"{name} a={a:g}", "antx_2dof", None, rig_design(hed, g), a,
                            axes=("x",), seed=seed, noise=noise, thesis=th))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2],
                   help="stair step sizes a [m] (0.02 0.05 0.1 0.2); 0.05 is documented")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (1)")
    p.add_argument("--no-noise", action="store_true", help="noise-free sensors")
    p.add_argument("--workers", type=int, default=2, help="parallel runs (2)")
    p.add_argument("--out", type=Path, default=Path("runs/studies/table_2_2"),
                   help="directory for PNG figures (runs/studies/table_2_2)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    a = p.parse_args(argv)
    results = run_map(run_stair, cases_2_2(a.steps, a.seed, not a.no_noise),
                      workers=a.workers)
    report(results, "Table 2.2 (SITL antx_2dof, stair a*[0,1,2,1,0,-1,-2,-1,0] m in x, 5 s "
           "holds); e^x of eq. (2.28)", THESIS_2_2, a.steps, "hedging g100",
           None if a.no_figures else a.out, "fig2_8-2_11")
    return 0


if __name__ == "__main__":
    sys.exit(main())

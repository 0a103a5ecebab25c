"""Tables 10.3/10.4 over seeds (thesis §10.4, Algorithm 4): the transfer mission, in-process.

Usage::

    python -m studies.transfer_seeds                        # both missions, seeds 0-4
    python -m studies.transfer_seeds --missions missions/transfer_antx_l1_to_adam0.yaml \\
        --seeds 0 1 2 --json out.json

Flies each transfer mission (default: the stock-PX4 source ``transfer_antx_to_adam0.yaml``
and the L1 source ``transfer_antx_l1_to_adam0.yaml``) once per seed with
:class:`gcs.transfer_runner.TransferRunner` over in-process arenas (no log), as
``gcs transfer MISSION --seed S`` does, and prints the source's e_pos per trial (Table
10.3) and the first target trial per case with its ratio to No TL (Table 10.4) as
mean +- std over the seeds, beside the thesis.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from studies.output import write_json

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = [ROOT / "missions" / "transfer_antx_to_adam0.yaml",
            ROOT / "missions" / "transfer_antx_l1_to_adam0.yaml"]
THESIS_10_3 = [0.7675, 0.0902, 0.0296]  # source e_pos [m], j = 0, 1, 2
THESIS_10_4 = {"no_tl": 0.7244, "nominal": 0.0814, "uncertain": 0.0989}  # first trial [m]


@contextmanager
def _arena(case, m, seed, flog):
    from gcs.inprocess import InProcessArena
    from gcs.links import InProcessLink

    world = InProcessArena(m.vehicle, m.arena, seed=seed, profile=m.profile)
    world.run(1.0)
    yield InProcessLink(world)


def fly(mission: Path, seed: int) -> dict[str, object]:
    """One transfer run: source e_pos per trial, first target trial and ratio per case."""
    from gcs.transfer_mission import load_transfer_mission
    from gcs.transfer_runner import TransferRunner

    tm = load_transfer_mission(mission)
    run = TransferRunner(tm, _arena, seed=seed, progress=lambda s: None).run()
    out: dict[str, object] = {"source": [float(e) for e in run.source.e_pos]}
    for case, res in run.targets.items():
        out[case] = float(res.e_pos[0])
        if case != "no_tl" and "no_tl" in run.targets:
            out[f"{case}_ratio"] = float(run.ratio(case))
    return out


def _ms(v) -> str:
    v = np.asarray(v, float)
    return f"{v.mean():.4f} +- {v.std(ddof=1) if v.size > 1 else 0.0:.4f}"


def format_mission(name: str, runs: list[dict]) -> str:
    n = min(len(r["source"]) for r in runs)
    out = [f"{name}: {len(runs)} seeds; e_pos [m] mean +- std",
           "  Table 10.3, source: " + "; ".join(
               f"j={j} {_ms([r['source'][j] for r in runs])} (thesis {THESIS_10_3[j]:.4f})"
               for j in range(min(n, len(THESIS_10_3))))]
    for case, th in THESIS_10_4.items():
        if case not in runs[0]:
            continue
        line = f"  Table 10.4, {case:<9} {_ms([r[case] for r in runs])} (thesis {th:.4f})"
        if f"{case}_ratio" in runs[0]:
            line += (f"; ratio to No TL {_ms([100 * r[f'{case}_ratio'] for r in runs])} % "
                     f"(thesis {100 * th / THESIS_10_4['no_tl']:.1f} %)")
        out.append(line)
    stops = [len(r["source"]) for r in runs]
    out.append(f"  source trials flown (stops below 5 cm): {stops}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--missions", type=Path, nargs="+", default=MISSIONS,
                   help="transfer mission files (both in missions/)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(5)), help="seeds (0-4)")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    a = p.parse_args(argv)
    out = {}
    for mission in a.missions:
        runs = [fly(mission, s) for s in a.seeds]
        out[mission.stem] = {"seeds": a.seeds, "runs": runs}
        print(format_mission(mission.stem, runs), flush=True)
    write_json(a.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Lockstep against in-process (issue 14, acceptance 1-2): the default mission flown
``gcs fly --spawn`` (lockstep) and ``--inprocess`` with one seed; prints JSON with the
e_pos per trial of both, their largest difference (goal <= 1e-6 m; by construction 0),
the wall and CPU time of each run, the lockstep real-time factor (sim s / wall s of the
arena's own loop, from fcu-sim's log, and of the whole command), and the time fcu-sim
waited for the FCC.

    python benchmarks/lockstep_speed.py [--seed 4] [--mission missions/eight_antx_silc.yaml]

Run it beside CPU hogs (``python -c 'while 1: pass' &``) to see the load change the wall
time and nothing else.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gcs.flightlog.reader import iteration_records

REPO = Path(__file__).resolve().parents[1]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def fly(mission: str, seed: int, run: Path, *args: str) -> dict:
    c0, w0 = _children_cpu(), time.monotonic()
    out = subprocess.run([sys.executable, "-m", "gcs.cli", "fly", mission, "--seed", str(seed),
                          "--out", str(run), *args], cwd=REPO, capture_output=True, text=True)
    wall, cpu = time.monotonic() - w0, _children_cpu() - c0
    if out.returncode != 0:
        raise SystemExit(f"gcs fly {' '.join(args)} failed ({out.returncode}):\n"
                         f"{out.stdout[-2000:]}{out.stderr[-2000:]}")
    stops = [r for r in iteration_records(run / "run.mcap") if r.phase == "stop"]
    res = {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
           "e_pos_m": [r.e_pos for r in stops], "sim_s": stops[-1].t if stops else None}
    log = run / "fcu_sim.log"
    if log.is_file():
        m = re.search(r"lockstep: sim ([\d.]+) s in wall ([\d.]+) s \(([\d.]+)x real time\), "
                      r"(\d+) ticks, ([\d.]+) s waiting", log.read_text())
        if m:
            res |= {"arena_sim_s": float(m[1]), "arena_wall_s": float(m[2]),
                    "arena_rtf": float(m[3]), "ticks": int(m[4]),
                    "fcu_sim_waiting_for_fcc_s": float(m[5])}
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mission", default="missions/eight_antx_silc.yaml")
    p.add_argument("--seed", type=int, default=4)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        lock = fly(a.mission, a.seed, Path(tmp) / "lockstep", "--spawn", "--lockstep",
                   "--zenoh-port", "17447", "--instance", "7")
        inproc = fly(a.mission, a.seed, Path(tmp) / "inprocess", "--inprocess")
    diff = max(abs(x - y) for x, y in zip(lock["e_pos_m"], inproc["e_pos_m"], strict=True))
    print(json.dumps({"mission": a.mission, "seed": a.seed, "lockstep": lock,
                      "inprocess": inproc, "max_e_pos_difference_m": diff,
                      "goal": "difference <= 1e-6 m; lockstep >= 20x real time"}, indent=2))


if __name__ == "__main__":
    main()

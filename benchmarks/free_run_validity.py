"""Free-running trials against ``--speed`` (issue 14, acceptance 3): the default mission
flown ``gcs fly --spawn --free-run --speed K`` for each K, every trial's e_pos with the
runner's validity verdict (``gcs.trial_health``), beside the lockstep reference
(``--inprocess``, which lockstep equals bit for bit). A trial the host spoilt must show up
INVALID, never as a valid number: the ``suspect`` column flags a trial that was called
valid although its e_pos is more than ``--tolerance`` away from the reference.

    python benchmarks/free_run_validity.py [--speeds 1,2,4,8] [--seed 0] [--tolerance 0.01]

Prints one JSON object per run and a table at the end. The load of the host is printed
beside each run (the point is what load does to free-running trials).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.ports import ArenaPorts  # noqa: E402  (free, probed ports)

TRIAL = re.compile(r"trial j = (\d+)(?: \(repeat (\d+)\))?: trial (valid|INVALID)")
EPOS_VALID = re.compile(r"trial j = (\d+): e_pos = ([\d.]+) cm")
EPOS_INVALID = re.compile(r"j = (\d+): e_pos ([\d.]+) cm of an invalid trial")


def parse(out: str) -> list[dict]:
    """The trials of a ``gcs fly`` console output: j, attempt, verdict, e_pos [cm]."""
    trials: list[dict] = []
    for line in out.splitlines():
        if m := TRIAL.search(line):
            trials.append({"j": int(m[1]), "attempt": int(m[2] or 0),
                           "valid": m[3] == "valid", "e_pos_cm": None,
                           "why": line.split("INVALID", 1)[1].strip(" :") if m[3] ==
                           "INVALID" else ""})
        elif (m := EPOS_VALID.search(line) or EPOS_INVALID.search(line)) and trials:
            trials[-1]["e_pos_cm"] = float(m[2])
    return trials


def fly(mission: str, seed: int, run: Path, *args: str, timeout: float = 900) -> dict:
    w0, load = time.monotonic(), os.getloadavg()[0]
    try:
        out = subprocess.run([sys.executable, "-m", "gcs.cli", "fly", mission, "--seed",
                              str(seed), "--out", str(run), *args], cwd=REPO,
                             capture_output=True, text=True, timeout=timeout)
        text, code = out.stdout + out.stderr, out.returncode
    except subprocess.TimeoutExpired as e:
        text, code = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else \
            (e.stdout or ""), "timeout"
    last = [ln for ln in text.splitlines() if ln.startswith("gcs fly")][-1:]
    return {"args": " ".join(args), "exit": code, "wall_s": round(time.monotonic() - w0, 1),
            "load_before": round(load, 1), "trials": parse(text), "last_line": last}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mission", default="missions/eight_antx_silc.yaml")
    p.add_argument("--speeds", default="1,2,4,8")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tolerance", type=float, default=0.01,
                   help="m: a valid trial this far from the reference is flagged suspect")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ref = fly(a.mission, a.seed, Path(tmp) / "ref", "--inprocess")
        print(json.dumps({"reference": ref}), flush=True)
        ref_e = {t["j"]: t["e_pos_cm"] for t in ref["trials"] if t["valid"]}
        runs = []
        for k in [float(s) for s in a.speeds.split(",")]:
            r = fly(a.mission, a.seed, Path(tmp) / f"speed{k:g}", "--spawn", "--free-run",
                    "--speed", f"{k:g}", *ArenaPorts.probe().gcs_args())
            r["speed"] = k
            runs.append(r)
            print(json.dumps(r), flush=True)
    print(f"\n{'speed':>5} {'exit':>7} {'wall s':>7} {'load':>5}  trials (j: e_pos cm, verdict; "
          f"reference {', '.join(f'{v:.2f}' for v in ref_e.values())})")
    for r in runs:
        cells = []
        for t in r["trials"]:
            e = "n/a" if t["e_pos_cm"] is None else f"{t['e_pos_cm']:.2f}"
            verdict = "valid" if t["valid"] else "INVALID"
            ref_j = ref_e.get(t["j"])
            if t["valid"] and ref_j is not None and t["e_pos_cm"] is not None and \
                    abs(t["e_pos_cm"] - ref_j) > 100 * a.tolerance:
                verdict += " (suspect)"
            cells.append(f"{t['j']}{'r' * t['attempt']}: {e} {verdict}")
        print(f"{r['speed']:>5g} {str(r['exit']):>7} {r['wall_s']:>7.1f} {r['load_before']:>5.1f}"
              f"  {'; '.join(cells) or '-'}")


if __name__ == "__main__":
    main()

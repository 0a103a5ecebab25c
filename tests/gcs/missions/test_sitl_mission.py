"""A shortened learning mission through the three processes in lockstep (issue 6
acceptance 3, issue 14 item 2): ``gcs fly --spawn`` (lockstep by default) with 2 trials;
e_pos falls by at least 50 %, and every trial equals the same mission flown ``--inprocess``
bit for bit: e_pos, the applied U_j and the measured Y_j."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.flightlog.reader import iteration_records
from gcs.learn import relearn

REPO = Path(__file__).resolve().parents[3]


def _fly(mission: Path, run: Path, *args: str) -> float:
    w0 = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "gcs.cli", "fly", str(mission), "--seed", "4",
                          "--out", str(run), *args], cwd=REPO, capture_output=True, text=True,
                         timeout=220)
    print(out.stdout[-1200:])
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return time.monotonic() - w0


def _stops(run: Path):
    return [r for r in iteration_records(run / "run.mcap") if r.phase == "stop"]


@pytest.mark.timeout(300)
def test_two_trial_mission_in_lockstep_equals_inprocess(tmp_path, arena_ports):
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 2
    mission = tmp_path / "short.yaml"
    mission.write_text(yaml.safe_dump(data))
    wall = _fly(mission, tmp_path / "lockstep", "--spawn", *arena_ports.gcs_args())
    _fly(mission, tmp_path / "inprocess", "--inprocess")
    lock, inproc = _stops(tmp_path / "lockstep"), _stops(tmp_path / "inprocess")
    assert len(lock) == len(inproc) == 2
    for a, b in zip(lock, inproc, strict=True):
        print(f"j = {a.j}: e_pos lockstep {a.e_pos!r} m, in-process {b.e_pos!r} m")
        assert a.e_pos == b.e_pos
        assert np.array_equal(np.asarray(a.U_j), np.asarray(b.U_j))
        assert np.array_equal(np.asarray(a.Y_j), np.asarray(b.Y_j))
    assert lock[1].e_pos <= 0.5 * lock[0].e_pos  # 81.9 -> 12.5 cm
    sim_t = lock[-1].t
    print(f"lockstep: {sim_t:.1f} s of sim time in {wall:.1f} s of wall, start-up included")
    assert max(r.max_abs_diff for r in relearn(tmp_path / "lockstep" / "run.mcap")) < 1e-9
    for name in ("fcu_sim.log", "fcc.log", "mocap.log", "report.md", "xy.png"):
        assert (tmp_path / "lockstep" / name).is_file(), name

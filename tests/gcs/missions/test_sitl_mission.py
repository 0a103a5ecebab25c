"""A shortened learning mission through the three processes (issue 6 acceptance 3):
``gcs fly --spawn`` with 2 trials at --speed 2; e_pos must fall by at least 50 %."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gcs.learn import relearn, stop_records

REPO = Path(__file__).resolve().parents[3]


@pytest.mark.timeout(240)
def test_two_trial_mission_through_three_processes(tmp_path, arena_ports):
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 2
    mission = tmp_path / "short.yaml"
    mission.write_text(yaml.safe_dump(data))
    run = tmp_path / "run"
    out = subprocess.run(
        [sys.executable, "-m", "gcs.cli", "fly", str(mission), "--spawn", "--speed", "2",
         *arena_ports.gcs_args(), "--out", str(run)],
        cwd=REPO, capture_output=True, text=True, timeout=220)
    print(out.stdout[-1500:])
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    e = [r["e_pos"] for r in stop_records(run / "run.mcap")]
    assert len(e) == 2
    assert e[1] <= 0.5 * e[0]  # measured at --speed 2: 81.7 -> 14.1 cm
    assert max(r.max_abs_diff for r in relearn(run / "run.mcap")) < 1e-9
    for name in ("fcu_sim.log", "fcc.log", "mocap.log", "report.md", "xy.png"):
        assert (run / name).is_file(), name

"""The transfer mission through the three processes: ``gcs transfer --spawn`` flies every
phase (source, then each target case) in its own spawned arena over Zenoh; the one MCAP
holds both vehicles' FCC set-points and status, and the target's first trial without
transfer is the same experiment as the source's first (both fly U = Y_d)."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gcs.flightlog import read_iterations

REPO = Path(__file__).resolve().parents[3]


@pytest.mark.timeout(300)
def test_reduced_transfer_through_three_processes(tmp_path, arena_ports):
    data = yaml.safe_load((REPO / "missions" / "transfer_antx_to_adam0.yaml").read_text())
    data["source"]["iterations"] = 1
    data["target"].update(iterations=1, cases=["no_tl", "nominal"])
    data["transfer"]["uncertainty"]["samples"] = 0
    mission = tmp_path / "short_transfer.yaml"
    mission.write_text(yaml.safe_dump(data))
    run = tmp_path / "run"
    out = subprocess.run(
        [sys.executable, "-m", "gcs.cli", "transfer", str(mission), "--spawn", "--speed", "2",
         *arena_ports.gcs_args(), "--out", str(run)],
        cwd=REPO, capture_output=True, text=True, timeout=280)
    print(out.stdout[-2000:])
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    from gcs.flightlog import read_log

    log = read_log(run / "run.mcap")
    for veh in ("antx", "adam0"):
        for ch in ("setpoint", "status"):
            assert len(log.topics[f"/fcc/{veh}/{ch}"]) > 100, (veh, ch)
        assert len(log.topics[f"/world/{veh}/truth"]) > 100, veh
    assert "/provenance" in log.topics
    stops = {r["case"]: r for r in read_iterations(run / "run.mcap")
             if r.get("phase") == "stop" and "case" in r}
    e_src, e_no = stops["source"]["e_pos"], stops["no_tl"]["e_pos"]
    assert stops["no_tl"]["vehicle"] == "adam0" and stops["source"]["vehicle"] == "antx"
    assert abs(e_no - e_src) <= 0.2 * e_src, (e_src, e_no)
    assert stops["nominal"]["e_pos"] < 0.5 * e_no
    for case in ("source", "no_tl", "nominal"):
        assert (run / case / "fcu_sim.log").is_file(), case
    assert (run / "report.md").is_file()

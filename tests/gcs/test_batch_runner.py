"""The batched tracking-only mission runner (gcs/batch_runner.py) and ``gcs sweep --batch``:
the nominal vehicle learns as in the full in-process mission, a member flies as it does
alone, bad input is refused, a tiny batched sweep writes what a sweep writes."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.batch_runner import Member, fly_batch
from gcs.cli import main as gcs_main
from gcs.flightlog.reader import iteration_records
from gcs.links import LinkOptions, open_link
from gcs.mission import load_mission
from gcs.runner import MissionAbortedError, MissionRunner
from gcs.sweep import run_sweep
from tests.dask_kit import local_cluster
from tests.gcs.sweep_kit import sweep_mission

ROOT = Path(__file__).resolve().parents[2]
SILC = ROOT / "missions" / "eight_antx_silc.yaml"
SWEEP = ROOT / "missions" / "sweep_antx.yaml"



@pytest.mark.timeout(120)
def test_the_nominal_member_learns_as_the_full_inprocess_mission(tmp_path):
    """``gcs fly missions/eight_antx_silc.yaml --inprocess`` against the batch, j = 0, 1, 2.

    They cannot be equal (other noise draws; no FCC tick, MAVLink float32 or mocap
    transport; a fixed hover instead of settle-until-still), and one arena run is one draw
    of the noise: the batch over twelve noise seeds of the same vehicle gives e_pos
    81.81 / 12.98 / 4.91 cm with a seed std of 0.27 / 0.38 / 0.41 cm, the arena
    81.34 / 13.61 / 4.60 cm. The arena must lie within 3 seed stds of the batch's mean
    (a systematic difference, e.g. the FCC's 4 ms tick delaying half the table samples by
    2 ms, would have to stay below that)."""
    m = load_mission(SILC)
    with open_link(m.vehicle, m.profile, m.arena, m.seed, LinkOptions(), None, tmp_path,
                   start=m.start) as link:
        arena = np.array(MissionRunner(m, link, progress=lambda _: None).run().e_pos)
    assert arena == pytest.approx([0.813, 0.136, 0.046], abs=0.002)  # docs/learning.md
    runs = fly_batch(m, [Member(seed) for seed in range(12)], 3)
    e = np.array([r.result.e_pos for r in runs])
    assert all(r.status == "ok" for r in runs)
    mean, std = e.mean(axis=0), e.std(axis=0)
    assert np.all(np.abs(arena - mean) < 3 * std), (arena, mean, std)
    assert np.all(std < [0.005, 0.006, 0.008])  # the tolerance stays a few millimetres
    assert np.all(np.diff(e, axis=1) < 0)  # every member learns
    # every trial started settled: inside the mission's settle tolerance
    assert max(max(r.settle_error) for r in runs) < m.settle_tolerance


def test_a_member_flies_in_its_batch_as_alone():
    """Members are independent: a perturbed member (body, wind, mocap noise) gives the same
    trials, tables and truth in a batch of three as in a batch of one, bit for bit."""
    m = load_mission(SWEEP)
    members = [Member(3),
               Member(4, {"mass": 1.1, "inertia": (0.9, 1.1, 1.0), "k_f": 0.95,
                          "c_drag": 1.8}, (0.6, -0.4), 0.0015),
               Member(5, {"mass": 0.9}, (-0.3, 0.2), 0.0003)]
    together = fly_batch(m, members, 2, record_truth=True)
    alone = fly_batch(m, members[1:2], 2, record_truth=True)[0]
    mid = together[1]
    assert mid.result.e_pos == alone.result.e_pos
    assert np.array_equal(mid.result.U_next, alone.result.U_next)
    assert np.array_equal(mid.truth_x, alone.truth_x)
    # and the members did differ (their own body, wind and noise)
    assert len({r.result.e_pos[1] for r in together}) == 3
    assert not np.array_equal(together[0].result.U_next, mid.result.U_next)


def test_refusals():
    m = load_mission(SILC)
    with pytest.raises(MissionAbortedError, match="controller: px4 only"):
        fly_batch(dataclasses.replace(m, controller="l1"), [Member(0)], 1)
    with pytest.raises(ValueError, match="no members"):
        fly_batch(m, [], 1)


def test_cli_refusals(tmp_path, capsys):
    path = str(sweep_mission(tmp_path, runs=1))
    assert gcs_main(["sweep", path, "--batch-size", "2"]) == 2
    assert "--batch-size needs --batch" in capsys.readouterr().err
    assert gcs_main(["sweep", path, "--batch", "--batch-size", "0"]) == 2
    assert "--batch-size = 0, must be >= 1" in capsys.readouterr().err
    data = yaml.safe_load(Path(path).read_text())
    data["controller"] = "l1"
    (tmp_path / "l1.yaml").write_text(yaml.safe_dump(data))
    assert gcs_main(["sweep", str(tmp_path / "l1.yaml"), "--batch"]) == 2
    assert "--batch flies controller: px4 only" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_a_tiny_batched_sweep_end_to_end(tmp_path, capsys):
    """``gcs sweep --batch``: result.json and run.mcap per run, the summary and report say
    which runner flew; batches of 2 give the numbers of one batch of 3."""
    path = sweep_mission(tmp_path, runs=3, trials=2, truth_hz=20.0)
    out = tmp_path / "one"
    assert gcs_main(["sweep", str(path), "--batch", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "BATCHED TRACKING-ONLY" in printed and "CPU" in printed
    assert "BATCHED TRACKING-ONLY" in (out / "report.md").read_text()
    s = json.loads((out / "summary.json").read_text())
    assert s["runner"] == "batch" and s["runs"] == 3 and s["stopped_early"] == 0
    assert s["cpu_seconds"] > 0
    for i in range(3):
        r = json.loads((out / f"run_{i:03d}" / "result.json").read_text())
        assert r["runner"] == "batch" and r["status"] == "ok" and len(r["e_pos"]) == 2
        assert 0.6 < r["e_pos"][0] < 1.0 and r["e_pos"][1] < 0.3  # j = 0 ~0.8 m, learning
        recs = [rec for rec in iteration_records(Path(r["mcap"])) if rec.phase == "stop"]
        assert [rec.j for rec in recs] == [0, 1]
        assert [rec.e_pos for rec in recs] == pytest.approx(r["e_pos"])
        assert np.array_equal(recs[1].U_j, recs[0].U_next)  # it flew what it learnt
    _, chunked = run_sweep(path, tmp_path / "two", workers=1, progress=False, batch=True,
                           batch_size=2)
    assert chunked["final_e_pos"] == s["final_e_pos"]
    assert chunked["per_trial"] == s["per_trial"]


@pytest.mark.timeout(180)
def test_batches_on_a_dask_cluster_fly_the_local_numbers(tmp_path):
    """``--batch --batch-size 1 --scheduler``: each batch is a task on a LocalCluster's
    worker and the summary is the local one."""
    pytest.importorskip("distributed")
    path = sweep_mission(tmp_path, runs=2, trials=2, truth_hz=10.0)
    _, local = run_sweep(path, tmp_path / "local", progress=False, batch=True)
    with local_cluster(1) as cluster:
        rc = gcs_main(["sweep", str(path), "--batch", "--batch-size", "1", "--no-progress",
                       "--out", str(tmp_path / "dask"), "--scheduler",
                       cluster.scheduler_address])
    assert rc == 0
    remote = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert remote["final_e_pos"] == local["final_e_pos"]
    assert remote["per_trial"] == local["per_trial"]

"""``gcs sweep``: perturbed whole missions in-process, one MCAP per run, the summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from fcu_sim.harness import Simulation
from fcu_sim.vehicle import load_vehicle
from gcs.cli import main as gcs_main
from gcs.flightlog.reader import iteration_records
from gcs.flightlog.schemas import truth_topic
from gcs.sweep import draw, load_sweep, run_sweep
from learnfly.config import ConfigError
from tests.dask_kit import local_cluster
from tests.gcs.sweep_kit import sweep_mission

ROOT = Path(__file__).resolve().parents[2]
MISSION = ROOT / "missions" / "sweep_antx.yaml"



def test_perturbed_vehicle_scales_the_body_only():
    v = load_vehicle("antx")
    p = v.perturbed(mass=1.2, inertia=(0.5, 1.0, 2.0), k_f=0.9, c_drag=3.0)
    assert p.body.mass == pytest.approx(1.2 * v.body.mass)
    assert np.allclose(np.diag(p.body.inertia), np.diag(v.body.inertia) * [0.5, 1.0, 2.0])
    assert p.body.k_f == pytest.approx(0.9 * v.body.k_f)
    assert p.body.c_drag == pytest.approx(3.0 * v.body.c_drag)
    assert p.px4 == v.px4 and p.targets == v.targets  # the autopilot is not told
    # the physics kernel and the simulation see the new numbers
    assert not np.array_equal(p.body.kernel_params, v.body.kernel_params)
    sim = Simulation(p, seed=0)
    assert sim.body.params.mass == pytest.approx(1.2 * v.body.mass)
    with pytest.raises(ValueError, match="mass factor = 0"):
        v.perturbed(mass=0.0)
    with pytest.raises(ValueError, match="c_drag factor = -1"):
        v.perturbed(c_drag=-1.0)
    assert v.perturbed(c_drag=0.0).body.c_drag == 0.0


def test_sweep_section_is_validated_with_one_line_errors(tmp_path):
    m, cfg = load_sweep(MISSION)
    assert cfg.runs == 32 and cfg.trials == 3 and set(cfg.perturb) == {
        "mass", "inertia", "k_f", "c_drag", "wind", "mocap_noise"}
    bad = {"perturb": {"mass": [1.2, 0.9]}}
    with pytest.raises(ConfigError, match=r"sweep\.perturb\.mass = \[1\.2, 0\.9\], must be"):
        load_sweep(sweep_mission(tmp_path, **bad))
    with pytest.raises(ConfigError, match=r"sweep\.perturb\.payload is not a perturbation"):
        load_sweep(sweep_mission(tmp_path, perturb={"payload": [0, 1]}))
    with pytest.raises(ConfigError, match=r"sweep\.run is not a known field"):
        load_sweep(sweep_mission(tmp_path, run=3))
    # the CLI refuses with exit code 2 and no traceback
    assert gcs_main(["sweep", str(sweep_mission(tmp_path, runs=0))]) == 2
    # draws depend on (seed, i) only, and stay in their ranges
    d = [draw(cfg, i) for i in range(50)]
    assert d[3] == draw(cfg, 3)
    for key, (lo, hi) in cfg.perturb.items():
        vals = np.ravel([x[key] for x in d])
        assert lo <= vals.min() and vals.max() <= hi and vals.std() > 0


def test_small_sweep_summary_matches_the_mcaps(tmp_path):
    path = sweep_mission(tmp_path, runs=2, trials=1, truth_hz=20.0)
    out = tmp_path / "sw"
    d, s = run_sweep(path, out, workers=1, progress=False)
    assert d == out and s["runs"] == 2 and s["trials"] == 1 and s["stopped_early"] == 0
    results = json.loads((out / "results.json").read_text())
    e_log = []
    for r in results:
        mcap = Path(r["mcap"])
        with mcap.open("rb") as f:  # an independent reader opens every run's log
            reader = make_reader(f)
            topics = [c.topic for _s, c, _m in reader.iter_messages()]
        n_truth = topics.count(truth_topic("antx"))
        assert n_truth == pytest.approx(20.0 * r["sim_seconds"], rel=0.1)
        recs = [rec for rec in iteration_records(mcap) if rec.phase == "stop"]
        assert [rec.j for rec in recs] == [0]
        e_log.append(recs[0].e_pos)
        assert r["e_pos"] == pytest.approx([recs[0].e_pos])
        assert 0.6 < recs[0].e_pos < 1.0  # j = 0 flies the reference: ~0.8 m (Table 9.4)
    row = s["per_trial"][0]
    assert row["n"] == 2
    assert row["median"] == pytest.approx(np.median(e_log))
    assert row["p5"] == pytest.approx(np.percentile(e_log, 5))
    assert row["p95"] == pytest.approx(np.percentile(e_log, 95))
    assert s["converged"] == sum(e < 0.05 for e in e_log) == 0
    assert s["worst"][0]["final_e_pos"] == pytest.approx(max(e_log))
    assert s["vehicle_seconds_per_wall_second"] > 0
    assert (out / "sweep.png").stat().st_size > 10_000 and (out / "report.md").is_file()


@pytest.mark.timeout(240)
def test_sweep_on_a_dask_cluster_flies_the_same_runs(tmp_path):
    """``--scheduler``: the runs go to a LocalCluster's worker process over TCP loopback and
    give the numbers of the local run (each run depends on its own seeds only)."""
    pytest.importorskip("distributed")
    path = sweep_mission(tmp_path, runs=1, trials=1, truth_hz=10.0)
    _, local = run_sweep(path, tmp_path / "local", workers=1, progress=False)
    with local_cluster(1) as cluster:
        rc = gcs_main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--no-progress",
                       "--scheduler", cluster.scheduler_address])
    assert rc == 0
    remote = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert remote["final_e_pos"] == local["final_e_pos"]
    assert remote["per_trial"] == local["per_trial"]

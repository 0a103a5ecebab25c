"""studies.table_9_2_nonlinear: the draws, the statistics, a tiny run end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studies.table_9_2_nonlinear import Task, draw_body, main, summarize
from tests.dask_kit import local_cluster

REPO = Path(__file__).resolve().parents[2]


def test_draws_are_uniform_within_the_level_and_reproducible():
    d = [draw_body(0, 20, p) for p in range(400)]
    assert d[7] == draw_body(0, 20, 7) and d[7] != draw_body(1, 20, 7)
    f = np.array([[x["mass"], *x["inertia"], x["k_f"]] for x in d])
    assert f.min() >= 0.8 and f.max() <= 1.2
    assert np.all(f.min(axis=0) < 0.81) and np.all(f.max(axis=0) > 1.19)  # the whole range
    assert abs(np.corrcoef(f.T)[0, 4]) < 0.15  # drawn independently per parameter


def _result(level, alg, seed, e):
    return {"task": Task(level, alg, seed, len(e), len(e[0])), "e_pos": np.array(e, float),
            "status": ["ok"] * len(e)}


def test_statistics_pool_the_seeds_and_count_the_lost():
    S0 = [[0.8, 0.10, 0.04, 0.02], [0.8, 0.12, 0.05, 0.03]]
    S1 = [[0.8, 0.14, 0.06, 0.04], [0.8, 0.30, np.nan, np.nan]]  # lost after j = 1
    K0 = [[0.8, 0.11, 0.05, 0.03], [0.8, 0.12, 0.06, 0.04]]
    K1 = [[0.8, 0.16, 0.07, 0.05], [0.8, 0.20, 0.08, 0.06]]
    rows = summarize([_result(5, "S-ILC", 0, S0), _result(5, "S-ILC", 1, S1),
                      _result(5, "K-ILC", 0, K0), _result(5, "K-ILC", 1, K1)], steady_from=2)
    s, k, p = rows[0]["S-ILC"], rows[0]["K-ILC"], rows[0]["paired"]
    assert (s["n"], s["lost"], k["n"], k["lost"]) == (3, 1, 4, 0)
    assert s["first"][0] == pytest.approx(0.12) and s["first"][1] == pytest.approx(0.02)
    assert s["steady"][0] == pytest.approx(np.mean([0.03, 0.04, 0.05]))
    assert s["first_seeds"] == pytest.approx((0.11, 0.14))  # the per-seed means
    assert k["first"][0] == pytest.approx(np.mean([0.11, 0.12, 0.16, 0.20]))
    # paired over the vehicles both flew to the end: K - S at j = 1 = 0.01, 0.0, 0.02
    assert p["first_K_minus_S"][0] == pytest.approx(0.01)
    assert p["first_S_better_frac"] == pytest.approx(2 / 3)


@pytest.mark.timeout(120)
def test_a_tiny_study_learns_at_every_level(capsys):
    rows = main(["--plants", "2", "--seeds", "0", "1", "--trials", "3", "--uncertainty",
                 "5", "40"])
    out, err = capsys.readouterr()
    assert "40% K-ILC seed 1: 2 vehicles flown" in err  # progress on stderr
    assert "first (j=1)" in out and "1.061 +- 0.217" in out  # beside the linear study
    for row in rows:
        for a in ("S-ILC", "K-ILC"):
            c = row[a]
            assert c["n"] == 4 and c["lost"] == 0
            assert 0.78 < c["E0"] < 0.86  # j = 0 flies the reference: ~0.81 m
            assert c["first"][0] < 0.2 * c["E0"] and c["steady"][0] < 0.08


def test_cli_refusals():
    for argv in (["--plants", "1"], ["--trials", "2"], ["--uncertainty", "80"],
                 ["--trials", "4", "--steady-from", "4"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2


@pytest.mark.timeout(180)
def test_the_cli_on_a_dask_cluster_prints_the_local_table():
    """``--scheduler``: the batches go to a LocalCluster's worker (by module name, not
    ``__main__``) and give the local numbers, line for line."""
    pytest.importorskip("distributed")

    def study(*args: str) -> list[str]:
        out = subprocess.run([sys.executable, "-m", "studies.table_9_2_nonlinear", "--plants",
                              "2", "--seeds", "0", "--trials", "3", "--uncertainty", "10",
                              *args], cwd=REPO, capture_output=True, text=True, timeout=150)
        assert out.returncode == 0, out.stderr[-2000:]
        return [line for line in out.stdout.splitlines() if "wall" not in line]

    local = study("--workers", "1")
    with local_cluster(1) as cluster:
        remote = study("--scheduler", cluster.scheduler_address)
    assert any("S-ILC" in line for line in local)
    assert remote == local

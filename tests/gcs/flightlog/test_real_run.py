"""A real in-process learning run (2 trials of missions/eight_antx_silc.yaml): every JSON
message of its MCAP fits its channel's schema, and gcs learn reproduces every U_{j+1}."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.flightlog import read_log
from gcs.learn import relearn
from tests.gcs.flightlog.schema_check import assert_log_fits

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("real")
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 2
    mission = d / "short.yaml"
    mission.write_text(yaml.safe_dump(data))
    assert gcs_main(["fly", str(mission), "--inprocess", "--out", str(d / "run")]) == 0
    return d / "run" / "run.mcap"


def test_every_message_fits_its_schema(run):
    log = read_log(run)
    assert log.complete and "refused" not in str(log.metadata["run_end"])
    json_topics = {t for t, td in log.topics.items() if td.encoding == "json"}
    assert {"/fcc/antx/status", "/fcc/antx/setpoint", "/iteration",
            "/world/antx/truth/twist", "/mocap/antx/tracking"} <= json_topics
    assert assert_log_fits(log) > 5000


def test_gcs_learn_reproduces_the_flown_update(run):
    rows = relearn(run)
    assert [r.j for r in rows] == [0]
    assert rows[0].max_abs_diff <= 1e-9

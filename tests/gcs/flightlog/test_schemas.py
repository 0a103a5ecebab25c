"""The JSON schemas say what is written: a synthetic run with every channel (FCU telemetry
and provenance included) fits them; an unknown or mistyped field does not; the summary
lists the provenance and marks the FCU telemetry rate."""

from __future__ import annotations

import copy
import io
import subprocess
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from gcs.flightlog import FlightLog, read_log
from gcs.flightlog import schemas as sch
from gcs.flightlog.__main__ import main as cli_main
from gcs.flightlog.provenance import ROOT, collect
from gcs.flightlog.validate import errors
from tests.gcs.flightlog import synth
from tests.gcs.flightlog.schema_check import assert_log_fits

REPO = Path(__file__).resolve().parents[3]
MISSION = "missions/eight_antx_silc.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("schemas")
    prov = collect(REPO / MISSION, [("antx", None), ("antx_2dof", None)], link="inprocess",
                   seed=5)
    with FlightLog(d) as log:
        assert log.log_provenance(0.0, prov)
        synth.write(log, 3.0, seed=5)
    return d / "run.mcap"


def test_every_channel_fits_its_schema(run):
    log = read_log(run)
    json_topics = {t for t, td in log.topics.items() if td.encoding == "json"}
    assert json_topics == set(sch.json_schemas(synth.VEH, synth.VEH))
    assert assert_log_fits(log) > 500


def _first(log, topic: str) -> dict:
    return copy.deepcopy(log[topic].messages[-1])


@pytest.mark.parametrize("topic, key, value, what", [
    ("/fcu/antx/telemetry", "thrust_sp", "half", "thrust_sp"),
    ("/fcu/antx/telemetry", "position", [0.0, 1.0], "position: 2 items"),
    ("/fcu/antx/telemetry", "landed_state", "FLYING", "landed_state"),
    ("/fcu/antx/telemetry", "mode", "HOLD", "mode"),  # MAVSDK name, not a NavState
    ("/fcc/antx/status", "table_iteration", 1.5, "table_iteration"),
    ("/fcc/antx/status", "armed", 1, "armed"),
    ("/fcc/antx/status", "state", "flying", "state"),
    ("/fcc/antx/setpoint", "k", True, "k"),
    ("/world/antx/truth/twist", "rates", None, "rates"),
    ("/iteration", "U_j", [[0.0, 1.0, 2.0]], "U_j[0]"),
    ("/provenance", "git_dirty", "no", "git_dirty"),
])
def test_mistyped_field_is_caught(run, topic, key, value, what):
    log = read_log(run)
    m = _first(log, topic)
    schema = sch.BY_TITLE[log[topic].schema_name]
    assert errors(schema, m) == []
    m[key] = value
    errs = errors(schema, m)
    assert errs and any(e.startswith(what) for e in errs), errs


@pytest.mark.parametrize("topic", ["/fcu/antx/telemetry", "/fcc/antx/status",
                                   "/fcc/antx/setpoint", "/world/antx/truth/twist",
                                   "/mocap/antx/tracking", "/iteration", "/provenance"])
def test_unknown_and_missing_fields_are_caught(run, topic):
    log = read_log(run)
    schema = sch.BY_TITLE[log[topic].schema_name]
    m = _first(log, topic)
    assert errors(schema, {**m, "bogus": 1}) == ["bogus: unknown field (the schema allows "
                                                 "no other fields)"]
    del m["t"]
    assert errors(schema, m) == ["<root>: required field 't' is missing"]


def test_nested_fields_are_checked(run):
    log = read_log(run)
    p = _first(log, "/provenance")
    p["vehicles"]["antx"]["px4_params"]["MPC_XY_P"] = "0.95"
    p["vehicles"]["antx"]["files"][0]["size"] = 3
    errs = errors(sch.PROVENANCE, p)
    assert errs == ["vehicles.antx.files[0].size: unknown field (the schema allows no other "
                    "fields)", "vehicles.antx.px4_params.MPC_XY_P: '0.95' is not of type "
                    "number"]


def test_check_command_fails_on_a_bad_message(tmp_path):
    with FlightLog(tmp_path) as log:
        s = synth.status(0, [0.0, 0.0, -2.0], [0.0, 0.0], synth.np.random.default_rng(0))
        assert log.log_status(synth.VEH, 0.0, s)
        assert log.log_status(synth.VEH, 0.05, {**s, "yaw_rate": 0.1})
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli_main(["check", str(tmp_path / "run.mcap")]) == 1
    assert "message 1 (t = 0.050 s): yaw_rate: unknown field" in buf.getvalue()


def test_provenance_record(run):
    p = read_log(run)["/provenance"].messages[0]
    assert p["mission_file"].endswith(MISSION)
    assert p["mission_text"] == (REPO / MISSION).read_text()
    v = p["vehicles"]
    assert p["run"] == {"link": "inprocess", "seed": 5}
    assert v["antx"]["profile"] == "base" and v["antx"]["px4_params"]["MPC_THR_HOVER"] > 0
    assert [f["path"] for f in v["antx_2dof"]["files"]] == ["learnfly/vehicles/antx_2dof.yaml",
                                                          "learnfly/vehicles/antx.yaml"]
    assert v["antx"]["files"][0]["text"] == (ROOT / "learnfly/vehicles/antx.yaml").read_text()
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], text=True,
                              capture_output=True, check=True).stdout.strip()
        assert p["git_revision"] == head and isinstance(p["git_dirty"], bool)
    with pytest.raises(ValueError, match="profiles"):
        collect(None, [("antx", "base"), ("antx", "ch2")])


def test_summary_lists_provenance_and_telemetry_rate(run):
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli_main(["summary", str(run)]) == 0
    text = buf.getvalue()
    row = next(x for x in text.splitlines() if x.startswith("/fcu/antx/telemetry"))
    assert row.endswith("<- FCU telemetry rate") and " 50.00 " in row
    assert "FCU telemetry /fcu/antx/telemetry: 50.00 Hz" in text
    assert "learnfly 0.1.0, git " in text and f"mission file {REPO / MISSION}" in text
    assert "  run link = inprocess, seed = 5" in text
    assert "vehicle antx_2dof: profile base, files learnfly/vehicles/antx_2dof.yaml, " \
           "learnfly/vehicles/antx.yaml, " in text

"""A learning run flown in-process end to end: the log reproduces the learning, the review
writes its table, plots and report."""

import numpy as np
import pytest

from gcs.cli import main as gcs_main
from gcs.learn import relearn, stop_records
from gcs.review import review


@pytest.fixture(scope="module")
def silc_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert gcs_main(["fly", "missions/eight_antx_silc.yaml", "--inprocess", "--out",
                     str(out)]) == 0
    return out


def test_silc_learns_the_eight_as_the_thesis(silc_run):
    recs = stop_records(silc_run / "run.mcap")
    e = np.array([r["e_pos"] for r in recs])
    assert len(e) == 3
    # issue 6 acceptance 1: e_pos at j = 2 <= 10 % of j = 0 and below 5 cm (Table 9.4:
    # 4.29 %, 1.8 cm); measured in-process: 81.2, 13.6, 4.6 cm (seed 0)
    assert e[2] <= 0.10 * e[0] and e[2] < 0.05
    assert e[1] < 0.5 * e[0]


def test_gcs_learn_reproduces_the_flown_setpoints(silc_run, capsys):
    rows = relearn(silc_run / "run.mcap")
    assert [r.j for r in rows] == [0, 1]
    assert max(r.max_abs_diff for r in rows) < 1e-9  # issue 6 acceptance 4
    assert gcs_main(["learn", str(silc_run / "run.mcap")]) == 0
    assert "recomputed U_1" in capsys.readouterr().out


def test_review_table_plots_and_report(silc_run, tmp_path):
    text, report = review(silc_run / "run.mcap", tmp_path)
    assert "e_pos [m]" in text and "thesis" in text
    for name in ("xy.png", "north.png", "e_pos.png", "report.md"):
        assert (tmp_path / name).stat().st_size > 1000 or name == "report.md"
    assert "![xy](xy.png)" in report.read_text()


def test_mcap_holds_every_channel(silc_run):
    from gcs.flightlog import read_log

    log = read_log(silc_run / "run.mcap")
    assert log.complete
    for topic, rate in (("/world/antx/truth", 250), ("/mocap/antx/pose", 100),
                        ("/fcc/antx/setpoint", 20), ("/fcc/antx/status", 20),
                        ("/fcu/antx/telemetry", 50)):
        td = log.topics[topic]
        span = td.t.max() - td.t.min()
        assert len(td) / span == pytest.approx(rate, rel=0.1), topic
    assert len(log.iterations()) == 6  # start and stop of 3 trials
    assert any("trial j = 2" in m["message"] for m in log.topics["/events"].messages)


def test_mcap_holds_telemetry_fields_and_provenance(silc_run):
    from gcs.flightlog import read_log

    log = read_log(silc_run / "run.mcap")
    tel = log.topics["/fcu/antx/telemetry"].messages
    for key in ("position", "velocity", "quaternion", "q_sp", "thrust_sp", "rates_sp", "mode",
                "armed", "landed", "landed_state"):
        assert key in tel[-1], key
    assert {m["mode"] for m in tel} >= {"AUTO_TAKEOFF", "AUTO_LOITER", "OFFBOARD", "AUTO_LAND"}
    assert tel[-1]["landed"] and not tel[-1]["armed"]
    (prov,) = log.topics["/provenance"].messages
    assert prov["mission_file"] == "missions/eight_antx_silc.yaml"
    assert "MPC_XY_P" in prov["vehicles"]["antx"]["px4_params"]

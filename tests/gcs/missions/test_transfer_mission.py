"""The two-drone transfer mission (thesis §10.4, Algorithm 4): the file loads, bad files are
refused with file, field and rule, and a shortened mission (N_S = 2, N_T = 1) flown in-process
shows the transferred first target trial clearly beating the no-transfer baseline, with the
tables, plots and report written from the log."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.flightlog import read_iterations
from gcs.transfer_mission import load_transfer_mission
from gcs.transfer_runner import transfer_table
from learnfly.config import ConfigError

MISSION = Path(__file__).resolve().parents[3] / "missions" / "transfer_antx_to_adam0.yaml"


def _write(tmp_path, mutate, name="bad.yaml"):
    data = yaml.safe_load(MISSION.read_text())
    mutate(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_mission_loads():
    tm = load_transfer_mission(MISSION)
    assert (tm.source.vehicle, tm.target.vehicle) == ("antx", "adam0")
    assert tm.e_pos_target == 0.05 and tm.N_S >= 3 and tm.N_T >= 1
    assert tm.cases == ("no_tl", "nominal", "uncertain")
    assert tm.maps.G1.den == (1.0, 1.752, 2.01) and tm.maps.G2.delay == 0.20  # eqs. 10.12-13
    assert (tm.maps.n_num, tm.maps.n_den, tm.maps.rel_num, tm.maps.rel_den) == (3, 3, 0.15, 0.10)


BAD = [
    (lambda d: d["source"].update(iterations=0), r"source.iterations = 0, must be in \[1, 50\]"),
    (lambda d: d["source"].update(e_pos_target=-1), r"source.e_pos_target = -1, must be in"),
    (lambda d: d["target"].update(vehicle="drone9"), r"target.vehicle = 'drone9', must be one"),
    (lambda d: d["target"].update(vehicle="antx"), r"target.vehicle = 'antx': the target must "
                                                   r"differ"),
    (lambda d: d["target"].update(cases=["nominal", "magic"]), r"target.cases = .*must be a "
                                                               r"non-empty list"),
    (lambda d: d["transfer"]["structure"].update(num=4), r"transfer.structure num = 4 > den"),
    (lambda d: d["transfer"].update(hold="cubic"), r"transfer.hold = 'cubic', must be one of"),
    (lambda d: d["transfer"]["uncertainty"].update(den=2.0), r"transfer.uncertainty.den = 2"),
    (lambda d: d["learning"].update(algorithm="none"), r"learning.algorithm = 'none'"),
    (lambda d: d["source"].update(colour="red"), r"source.colour is not a known field"),
    (lambda d: d["transfer"].update(target_model={"num": [1.0, 2.0, 3.0], "den": [1.0, 1.0]}),
     r"transfer.target_model is not a proper model"),
]


@pytest.mark.parametrize(("mutate", "message"), BAD)
def test_bad_fields_are_refused(tmp_path, mutate, message):
    path = _write(tmp_path, mutate)
    with pytest.raises(ConfigError) as err:
        load_transfer_mission(path)
    assert str(path) in str(err.value)
    assert re.search(message, str(err.value)), str(err.value)


def test_cli_refuses_with_exit_code_2(tmp_path, capsys):
    path = _write(tmp_path, lambda d: d["transfer"].update(tiebreak="coin"))
    assert gcs_main(["transfer", str(path), "--out", str(tmp_path / "run")]) == 2
    assert "transfer.tiebreak = 'coin'" in capsys.readouterr().err


def test_transfer_is_zero_state_about_the_hover_point():
    """M(0) = 1: a table resting at the hover point is unchanged (no start-up transient),
    and a step away from it is filtered by M."""
    M = ((0.5, 1.0), (2.0, 1.0))  # (0.5 s + 1) / (2 s + 1)
    p0 = np.array([0.0, 1.0])
    U = np.tile(p0, (50, 1))
    np.testing.assert_allclose(transfer_table(M, U, p0, 0.05, "foh"), U, atol=1e-12)
    U[10:] += 1.0
    U2 = transfer_table(M, U, p0, 0.05, "foh")
    np.testing.assert_allclose(U2[:10], U[:10], atol=1e-12)
    assert 1.0 < U2[-1, 1] < 2.0 and U2[-1, 1] > U2[11, 1]


def test_short_transfer_mission_beats_the_baseline(tmp_path, capsys):
    """N_S = 2, N_T = 1, nominal map only: the first adam0 trial with the transferred
    set-points is far below the one flown from U_1 = Y_d (acceptance: <= 20 %)."""
    def short(d):
        d["source"].update(iterations=2)
        d["target"].update(iterations=1, cases=["no_tl", "nominal"])
        d["transfer"]["uncertainty"].update(samples=0)

    path = _write(tmp_path, short, "short.yaml")
    out = tmp_path / "run"
    assert gcs_main(["transfer", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 10.3" in text and "Table 10.4" in text and "0.7244" in text
    recs = [r for r in read_iterations(out / "run.mcap") if r.get("phase") == "stop"]
    by_case = {}
    for r in recs:
        by_case.setdefault(r["case"], []).append(r)
    assert [r["vehicle"] for r in by_case["source"]] == ["antx", "antx"]
    assert by_case["source"][1]["e_pos"] < 0.5 * by_case["source"][0]["e_pos"]
    e_no, e_tl = by_case["no_tl"][0]["e_pos"], by_case["nominal"][0]["e_pos"]
    assert by_case["nominal"][0]["vehicle"] == "adam0" and "map" in by_case["nominal"][0]
    assert e_tl < 0.3 * e_no, (e_tl, e_no)
    for name in ("report.md", "transfer_e_pos.png", "transfer_xy.png", "transfer_north.png"):
        assert (out / name).is_file()
    from gcs.flightlog import read_log

    log = read_log(out / "run.mcap")  # everything a learning run logs, for both vehicles
    for veh in ("antx", "adam0"):
        for topic in (f"/fcc/{veh}/setpoint", f"/fcc/{veh}/status", f"/fcu/{veh}/telemetry",
                      f"/world/{veh}/truth", f"/mocap/{veh}/pose"):
            assert len(log.topics[topic]) > 100, topic
    (prov,) = log.topics["/provenance"].messages
    assert set(prov["vehicles"]) == {"antx", "adam0"}

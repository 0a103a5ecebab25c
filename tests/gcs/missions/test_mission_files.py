"""Mission files: the examples load; bad ones are refused before anything flies, with the
file and field named, and ``gcs fly`` exits with code 2."""

import re
from pathlib import Path

import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.mission import load_mission
from learnfly.config import ConfigError

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


@pytest.mark.parametrize("name", ["eight_antx_silc", "eight_antx_kilc", "identify_antx"])
def test_example_missions_load(name):
    m = load_mission(MISSIONS / f"{name}.yaml")
    assert m.vehicle == "antx" and m.trajectory.duration > 0


def _bad(tmp_path, mutate, name="bad.yaml"):
    data = yaml.safe_load((MISSIONS / "eight_antx_silc.yaml").read_text())
    mutate(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


BAD = [
    (lambda d: d.update(colour="red"), r"colour is not a known field"),
    (lambda d: d["learning"].update(algorithm="q-ilc"), r"learning.algorithm = 'q-ilc', must be "
                                                        r"one of s-ilc, k-ilc, none"),
    (lambda d: d["learning"].update(t_ilc=-0.05), r"learning.t_ilc = -0.05, must be in"),
    (lambda d: d["learning"].update(iterations="three"), r"learning.iterations = 'three', must "
                                                         r"be an integer"),
    (lambda d: d.update(vehicle="drone9"), r"vehicle = 'drone9', must be one of"),
    (lambda d: d["trajectory"].update(type="circle"), r"trajectory.type = 'circle'"),
    (lambda d: d["trajectory"].update(center=[5.8, 0.0]), r"trajectory leaves the arena"),
    (lambda d: d["trajectory"].update(altitude=5.0), r"trajectory.altitude = 5, must be in"),
    (lambda d: d["safety"].update(speed_limit=1.0), r"above safety.speed_limit = 1 m/s"),
    (lambda d: d["learning"]["smoother"].update(Q=0.0), r"learning.smoother.Q = 0, must be in"),
    (lambda d: d["learning"].update(model={"source": "file", "file": "m.yaml"}),
     r"learning.model.source = 'file', must be one of thesis, identified"),
    (lambda d: d.update(trajectory={"type": "table", "file": "missing.csv"}),
     r"trajectory.file = 'missing.csv': file not found"),
    (lambda d: d["trajectory"].update(type="table", file="x.csv"),
     r"trajectory.laps is not a known field"),
    (lambda d: d.update(controller="pid"), r"controller = 'pid', must be one of"),
    (lambda d: d["settle"].update(tolerance="5cm"), r"settle.tolerance = '5cm', must be a number"),
]


@pytest.mark.parametrize(("mutate", "message"), BAD)
def test_bad_missions_are_refused_naming_file_and_field(tmp_path, mutate, message):
    path = _bad(tmp_path, mutate)
    with pytest.raises(ConfigError, match=message) as exc:
        load_mission(path)
    assert str(path) in str(exc.value)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_mission(tmp_path / "none.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("mission: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_mission(broken)


def test_gcs_fly_exits_2_before_flying(tmp_path, capsys):
    path = _bad(tmp_path, lambda d: d["learning"].update(t_ilc=0.0))
    assert gcs_main(["fly", str(path), "--inprocess", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert re.search(r"mission refused: .*bad.yaml: learning.t_ilc = 0", err)
    assert not (tmp_path / "run").exists()  # nothing flew, nothing was logged


def test_table_trajectory_from_csv(tmp_path):
    csv = tmp_path / "square.csv"
    csv.write_text("t,north,east\n0,0,0\n2,1,0\n4,1,1\n6,0,1\n8,0,0\n")
    path = _bad(tmp_path, lambda d: d.update(trajectory={"type": "table", "file": "square.csv",
                                                          "altitude": 1.5}), name="sq.yaml")
    m = load_mission(path)
    assert m.trajectory.duration == 8.0
    assert m.trajectory.position([3.0])[0].tolist() == [1.0, 0.5, -1.5]


@pytest.mark.parametrize("command", [["--help"], ["fly", "--help"], ["mocap", "--help"],
                                     ["up", "--help"], ["review", "--help"],
                                     ["transfer", "--help"]])
def test_every_gcs_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        gcs_main(command)
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out

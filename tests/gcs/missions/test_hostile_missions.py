"""Hostile mission files (issue 15, item 5): every kind is refused by ``gcs fly`` with exit
code 2, the file named, no traceback, within 2 s, nothing flown and no run directory made."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.mission import load_mission
from learnfly.config import ConfigError, MultiConfigError

MISSIONS = Path(__file__).resolve().parents[3] / "missions"
BASE = yaml.safe_load((MISSIONS / "eight_antx_silc.yaml").read_text())


def _mission(**changes):
    """The default mission as a dict with top-level or dotted-path ``changes``."""
    import copy

    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        *head, last = key.split("__")
        d = data
        for h in head:
            d = d.setdefault(h, {})
        d[last] = value
    return data


def _yaml(**changes):
    return lambda d: (d / "m.yaml").write_text(yaml.safe_dump(_mission(**changes)))


def _text(text: str, name: str = "m.yaml"):
    return lambda d: (d / name).write_text(text)


def _bytes(data: bytes):
    return lambda d: (d / "m.yaml").write_bytes(data)


def _table(csv: bytes, **changes):
    def make(d):
        (d / "t.csv").write_bytes(csv)
        (d / "m.yaml").write_text(yaml.safe_dump(_mission(
            trajectory={"type": "table", "file": "t.csv", "altitude": 1.5}, **changes)))
    return make


GOOD = yaml.safe_dump(BASE)
LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n"
    for p, c in zip("abcdefgh", "bcdefghi", strict=True)) + GOOD

KINDS = {
    "unknown_field": _yaml(colour="red"),
    "unknown_nested_field": _yaml(learning__gain=2.0),
    "algorithm": _yaml(learning__algorithm="q-ilc"),
    "negative_t_ilc": _yaml(learning__t_ilc=-0.05),
    "iterations_text": _yaml(learning__iterations="three"),
    "vehicle": _yaml(vehicle="drone9"),
    "trajectory_type": _yaml(trajectory__type="circle"),
    "outside_arena": _yaml(trajectory__center=[5.8, 0.0]),
    "altitude": _yaml(trajectory__altitude=5.0),
    "speed_limit": _yaml(safety__speed_limit=1.0),
    "smoother_zero": _yaml(learning__smoother__Q=0.0),
    "model_source": _yaml(learning__model={"source": "file"}),
    "controller": _yaml(controller="pid"),
    "tolerance_text": _yaml(settle__tolerance="5cm"),
    "table_missing": _yaml(trajectory={"type": "table", "file": "missing.csv"}),
    "zero_iterations": _yaml(learning__iterations=0),
    "profile_nope": _yaml(profile="nope"),
    "profile_list": _yaml(profile=["ch2"]),
    "lifted_200_gib": _yaml(trajectory__laps=5, trajectory__time_scale=7.0,
                            learning__t_ilc=0.005),
    "table_rows": _yaml(trajectory__laps=20, trajectory__time_scale=10.0,
                        learning__t_ilc=0.005, learning__algorithm="none"),
    "name_up_two": _yaml(mission="../.."),
    "name_absolute": _yaml(mission="/tmp/owned"),
    "name_nul": _text(GOOD.replace("mission: eight_antx_silc", 'mission: "a\\0b"')),
    "name_long": _yaml(mission="x" * 5000),
    "name_empty": _yaml(mission=""),
    "arena_path": _yaml(arena="../../etc/passwd"),
    "log_dir_empty": _yaml(logging={"dir": " "}),
    "binary_garbage": _bytes(bytes(range(256)) * 64),
    "nul_bytes": _bytes(GOOD.encode() + b"\x00\x00"),
    "latin1": _bytes(GOOD.encode() + "# caf\xe9\n".encode("latin-1")),
    "deep_lists": _text("mission: " + "[" * 10000 + "]" * 10000 + "\n"),
    "deep_mappings": _text("a: " + "{a: " * 100 + "1" + "}" * 100 + "\n"),
    "mixed_keys": _text(GOOD + "1: one\n"),
    "complex_key": _text(GOOD + "? [a, b]\n: c\n"),
    "billion_laughs": _text(LAUGHS),
    "alias": _text("s: &s {tolerance: 0.05}\n" + GOOD.replace("settle:", "settle: *s\nx:")),
    "fifty_megabytes": lambda d: (d / "m.yaml").write_bytes(GOOD.encode() + b"#" * (50 << 20)),
    "huge_integer": _text(GOOD.replace("seed: 0", "seed: " + "9" * 6000)),
    "float_overflow": _text(GOOD.replace("t_ilc: 0.05", "t_ilc: 1e999")),
    "date_value": _text(GOOD.replace("seed: 0", "seed: 2001-12-14")),
    "binary_tag": _text(GOOD.replace("seed: 0", "seed: !!binary aGVsbG8=")),
    "python_tag": _text(GOOD + "x: !!python/object/apply:os.system ['true']\n"),
    "top_level_list": _text("- mission: x\n"),
    "empty_file": _text(""),
    "syntax_error": _text("mission: [unclosed\n"),
    "csv_ragged": _table(b"t,north,east\n0,0,0\n1,0\n2,0,0,9\n"),
    "csv_binary": _table(bytes(range(256)) * 16),
    "csv_nan": _table(b"0,0,0\n1,nan,0\n2,0,0\n"),
    "csv_inf": _table(b"0,0,0\n1,1e999,0\n2,0,0\n"),
    "csv_t_decreasing": _table(b"0,0,0\n2,0,0\n1,0,0\n"),
    "csv_huge": _table(b"0,0,0\n" * (2 << 20)),
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_hostile_mission_is_refused_with_exit_2(kind, tmp_path, capsys):
    KINDS[kind](tmp_path)
    path, run = tmp_path / "m.yaml", tmp_path / "run"
    cwd = os.getcwd()
    os.chdir(tmp_path)  # a relative logging.dir or mission name would land here
    try:
        t0 = time.monotonic()
        code = gcs_main(["fly", str(path), "--inprocess"])
        elapsed = time.monotonic() - t0
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and f"mission refused: {path}" in err
    assert elapsed < 2.0, f"{kind}: {elapsed:.2f} s"
    assert not run.exists() and not (tmp_path / "runs").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) <= ["m.yaml", "t.csv"]


def test_corpus_has_at_least_the_43_kinds_of_the_issue():
    assert len(KINDS) >= 43


def test_every_error_of_a_file_is_reported_at_once(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(_mission(colour="red", controller="pid",
                                            learning__t_ilc=-1.0, settle__hold="long",
                                            mission="../..")))
    with pytest.raises(MultiConfigError) as exc:
        load_mission(path)
    fields = sorted(e.field for e in exc.value.errors)
    assert fields == ["colour", "controller", "learning.t_ilc", "mission", "settle.hold"]
    assert str(exc.value).startswith(f"{path}: 5 errors:")


def test_a_single_error_keeps_its_one_line_form(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(_mission(learning__iterations=0)))
    with pytest.raises(ConfigError) as exc:
        load_mission(path)
    assert not isinstance(exc.value, MultiConfigError)
    assert str(exc.value) == f"{path}: learning.iterations = 0, must be in [1, 100]"


def test_lifted_model_memory_is_checked_at_load(tmp_path):
    path = tmp_path / "m.yaml"
    KINDS["lifted_200_gib"](tmp_path)
    with pytest.raises(ConfigError, match=r"learning.t_ilc = 0.005 s over 154.0 s gives N = "
                                          r"30801 samples: the lifted model needs ~226.2 GiB, "
                                          r"more than 1 GiB \(N <= 2896\)"):
        load_mission(path)


def test_real_process_exits_2_without_traceback(tmp_path):
    """``gcs fly`` as a process, for three of the kinds that used to crash it."""
    for kind in ("billion_laughs", "deep_lists", "csv_binary"):
        KINDS[kind](tmp_path)
        proc = subprocess.run([sys.executable, "-m", "gcs.cli", "fly", str(tmp_path / "m.yaml"),
                               "--inprocess"], cwd=tmp_path, capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and proc.stderr.count("\n") <= 2


def test_transfer_mission_reports_every_error_and_refuses_unsafe_names(tmp_path):
    from gcs.transfer_mission import load_transfer_mission

    data = yaml.safe_load((MISSIONS / "transfer_antx_to_adam0.yaml").read_text())
    data.update(mission="../..", colour="red")
    data["source"]["profile"] = "nope"
    data["trajectory"]["altitude"] = 9.0
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(MultiConfigError) as exc:
        load_transfer_mission(path)
    fields = sorted(e.field for e in exc.value.errors)
    assert fields == ["colour", "mission", "source.profile", "trajectory.altitude"], fields
    assert load_transfer_mission(MISSIONS / "transfer_antx_to_adam0.yaml").N_T == 3

"""Two vehicles learning at once in one lockstep arena (issue 14, item 7): ``gcs fleet``
flies ANT-X and ADAM-0 on one clock (one mocap tracking both, two fcu-sims, two FCCs);
each vehicle's trials equal the same member mission flown alone in-process, bit for bit.
The fleet file's checks and the separation guard are tested on their own."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from gcs.fleet import SeparationGuard, load_fleet
from gcs.flightlog.reader import iteration_records
from learnfly.config import ConfigError
from tests.ports import free_port

REPO = Path(__file__).resolve().parents[2]
MEMBERS = ("eight_antx_south.yaml", "eight_adam0_north.yaml")


def _instance_base() -> int:
    """Two fcu-sim instances whose fixed ports (14540+i, 14580+i, 18570+i) are free."""
    for base in range(1, 38):
        try:
            socks = []
            for i in (base, base + 1):
                for port in (14540 + i, 14580 + i, 18570 + i):
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    socks.append(s)
                    s.bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    pytest.skip("no two free fcu-sim instances in 1-38")


def _short_fleet(tmp_path: Path, trials: int) -> Path:
    for name in MEMBERS:
        data = yaml.safe_load((REPO / "missions" / name).read_text())
        data["learning"]["iterations"] = trials
        (tmp_path / name).write_text(yaml.safe_dump(data))
    fleet = yaml.safe_load((REPO / "missions" / "fleet_antx_adam0.yaml").read_text())
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(fleet))
    return path


def _run(args: list[str], timeout: float) -> str:
    out = subprocess.run([sys.executable, "-m", "gcs.cli", *args], cwd=REPO,
                         capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout


@pytest.mark.timeout(400)
def test_two_vehicles_learning_at_once_equal_each_flying_alone(tmp_path):
    fleet = _short_fleet(tmp_path, trials=2)
    w0 = time.monotonic()
    text = _run(["fleet", str(fleet), "--out", str(tmp_path / "fleet"), "--instance",
                 str(_instance_base()), "--zenoh-port", str(free_port(socket.SOCK_STREAM))],
                360)
    wall = time.monotonic() - w0
    print(text[-800:], f"\nfleet wall time {wall:.1f} s (start-up included)")
    together = [r for r in iteration_records(tmp_path / "fleet" / "run.mcap")
                if r.phase == "stop"]
    for i, name in enumerate(MEMBERS):
        run = tmp_path / f"alone{i}"
        _run(["fly", str(tmp_path / name), "--inprocess", "--seed", str(i), "--out", str(run)],
             200)
        alone = [r for r in iteration_records(run / "run.mcap") if r.phase == "stop"]
        mine = [r for r in together if r.mission == alone[0].mission]
        assert len(mine) == len(alone) == 2
        for a, b in zip(mine, alone, strict=True):
            print(f"{a.mission} j = {a.j}: e_pos together {a.e_pos!r}, alone {b.e_pos!r}")
            assert a.e_pos == b.e_pos
            assert np.array_equal(np.asarray(a.Y_j), np.asarray(b.Y_j))
        assert mine[1].e_pos < 0.5 * mine[0].e_pos  # both learn
    assert "closest approach" in text


def test_fleet_files_are_checked(tmp_path):
    f = load_fleet(REPO / "missions" / "fleet_antx_adam0.yaml")
    assert [m.vehicle for m in f.members] == ["antx", "adam0"]
    assert [m.seed for m in f.members] == [0, 1]
    for name in MEMBERS:
        (tmp_path / name).write_text((REPO / "missions" / name).read_text())
    same = tmp_path / "same.yaml"
    same.write_text("members: [eight_antx_south.yaml, eight_antx_south.yaml]\n")
    with pytest.raises(ConfigError, match="must differ"):
        load_fleet(same)
    near = yaml.safe_load((REPO / "missions" / MEMBERS[1]).read_text())
    near["trajectory"]["center"] = [-1.5, 0.0]
    near["start"] = [-1.0, 2.0]
    (tmp_path / "near.yaml").write_text(yaml.safe_dump(near))
    close = tmp_path / "close.yaml"
    close.write_text("members: [eight_antx_south.yaml, near.yaml]\n")
    with pytest.raises(ConfigError, match="come within"):
        load_fleet(close)
    one = tmp_path / "one.yaml"
    one.write_text("members: [eight_antx_south.yaml]\n")
    with pytest.raises(ConfigError, match="2 to 4 mission files"):
        load_fleet(one)


def test_separation_guard_lands_every_vehicle_once():
    sent = []
    clock = SimpleNamespace(command=lambda node, cmd: sent.append((node.vehicle, cmd.kind)))

    def link(name, p):
        return SimpleNamespace(node=SimpleNamespace(vehicle=name, truth_position=np.array(p)),
                               clock=clock)

    links = {"antx": link("antx", [0.0, 0.0, -2.0]), "adam0": link("adam0", [3.0, 0.0, -2.0])}
    guard = SeparationGuard(SimpleNamespace(min_separation=1.0), links, say=lambda t: None)
    guard(1.0)
    assert guard.violated is None and guard.closest == 3.0 and not sent
    links["adam0"].node.truth_position = np.array([0.6, 0.0, -2.0])
    guard(1.1)
    guard(1.2)
    assert guard.violated and "0.60 m apart at 1.10 s" in guard.violated
    assert sent == [("antx", "land"), ("adam0", "land")]

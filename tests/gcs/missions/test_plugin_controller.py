"""Plug-in points (issue 17, item 6): a tiny external package, built as a wheel and
installed with pip into a fresh virtual environment, registers a position controller
(``learnfly.controllers``) and a learner (``learnfly.learners``) through entry points;
a mission file names them and ``gcs fly --inprocess`` flies them in that environment.

The controller passes the reference through as PX4 position set-points at the FCC's
control rate (100 Hz, where the built-in ``px4`` streams 20 Hz on the table grid: trial 0
must fly within 10 % of it) and counts its calls in its status internals; the
learner is P-type ILC, U_{j+1} = U_j + 0.5 (Y_d - Y_j), so e_pos must fall (slowly: it
ignores the loop's lag)."""

from __future__ import annotations

import base64
import hashlib
import os
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import pytest
import yaml

from gcs.flightlog import read_log
from gcs.mission import load_mission
from learnfly import plugins

REPO = Path(__file__).resolve().parents[3]

TINY = textwrap.dedent('''
    """A tiny learnfly plug-in package (tests/gcs/missions/test_plugin_controller.py)."""
    import numpy as np

    from fcc.actions import PositionSetpoint
    from gcs.learning.qilc import ILCStep


    class Passthrough:
        high_rate = True  # called at the FCC's control rate (100 Hz)

        def __init__(self, model):
            self.calls = 0
            self.mass = model.mass

        def command(self, t, state, p_d, yaw):
            self.calls += 1
            return PositionSetpoint(p_d, yaw=yaw), True, ""

        def status(self):
            return {"calls": self.calls, "mass": self.mass}


    class PTypeILC:
        def __init__(self, model, params):
            self.gain = 0.5

        def update(self, U_j, Y_j, Y_d):
            U = np.asarray(U_j) + self.gain * (np.asarray(Y_d) - np.asarray(Y_j))
            z = np.zeros_like(U)
            return ILCStep(U, z, z, False, ("p-type",))
''')
ENTRY_POINTS = textwrap.dedent("""
    [learnfly.controllers]
    tiny-passthrough = tiny_learnfly_plugin:Passthrough

    [learnfly.learners]
    p-ilc = tiny_learnfly_plugin:PTypeILC
""")


def _wheel(d: Path) -> Path:
    """tiny_learnfly_plugin-0.1-py3-none-any.whl, written by hand (PEP 427)."""
    dist = "tiny_learnfly_plugin-0.1.dist-info"
    files = {"tiny_learnfly_plugin/__init__.py": TINY,
             f"{dist}/METADATA": "Metadata-Version: 2.1\nName: tiny-learnfly-plugin\n"
                                 "Version: 0.1\n",
             f"{dist}/WHEEL": "Wheel-Version: 1.0\nGenerator: hand\nRoot-Is-Purelib: true\n"
                              "Tag: py3-none-any\n",
             f"{dist}/entry_points.txt": ENTRY_POINTS}
    record = []
    for name, text in files.items():
        h = base64.urlsafe_b64encode(hashlib.sha256(text.encode()).digest()).rstrip(b"=")
        record.append(f"{name},sha256={h.decode()},{len(text.encode())}")
    files[f"{dist}/RECORD"] = "\n".join([*record, f"{dist}/RECORD,,"]) + "\n"
    path = d / "tiny_learnfly_plugin-0.1-py3-none-any.whl"
    with zipfile.ZipFile(path, "w") as z:
        for name, text in files.items():
            z.writestr(name, text)
    return path


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh venv that sees this interpreter's packages (a .pth file) and has the tiny
    package pip-installed; returns its python."""
    d = tmp_path_factory.mktemp("plugin")
    env_dir = d / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True,
                   timeout=120)
    py = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], capture_output=True, text=True,
                               check=True).stdout.strip())
    (site / "learnfly_parent.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    out = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install",
                          "--no-index", "--no-deps", "--quiet", str(_wheel(d))],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return py


def _fly(py: Path | None, d: Path, name: str, controller: str, algorithm: str,
         iterations: int) -> Path:
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data.update(controller=controller, mission=name)
    data["learning"].update(algorithm=algorithm, iterations=iterations)
    mission = d / f"{name}.yaml"
    mission.write_text(yaml.safe_dump(data))
    run = d / name
    args = ["fly", str(mission), "--inprocess", "--out", str(run)]
    if py is None:
        from gcs.cli import main

        assert main(args) == 0
    else:
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        out = subprocess.run([str(py), "-m", "gcs.cli", *args], capture_output=True, text=True,
                             env=env, timeout=300, cwd=REPO)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return run / "run.mcap"


def _e_pos(path: Path) -> list[float]:
    log = read_log(path)
    return [m["e_pos"] for m in log["/iteration"].messages if m["phase"] == "stop"]


def test_the_plugins_are_found_only_where_installed(venv):
    code = ("from learnfly import plugins; print(plugins.controller_names()); "
            "print(plugins.learner_names())")
    out = subprocess.run([str(venv), "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)}).stdout.splitlines()
    assert out == [str(("px4", "mrac", "mrac-hedging", "l1", "tiny-passthrough")),
                   str(("s-ilc", "k-ilc", "p-ilc"))]
    assert "tiny-passthrough" not in plugins.controller_names()  # not in this environment


def test_a_mission_naming_a_missing_plugin_is_refused(tmp_path):
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["controller"] = "tiny-passthrough"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"controller.*tiny-passthrough.*px4, mrac"):
        load_mission(path)


def test_an_installed_plugin_controller_and_learner_fly(venv, tmp_path):
    plug = _fly(venv, tmp_path, "plug", "tiny-passthrough", "p-ilc", 2)
    stock = _fly(None, tmp_path, "stock", "px4", "s-ilc", 1)
    e_plug, e_stock = _e_pos(plug), _e_pos(stock)
    print(f"e_pos per trial [cm]: plug-in controller + P-type ILC "
          f"{[round(100 * e, 2) for e in e_plug]}, px4 + s-ilc {[100 * e_stock[0]]}")
    assert e_plug[0] == pytest.approx(e_stock[0], rel=0.1)  # the passthrough flies like px4
    assert e_plug[1] < 0.95 * e_plug[0]  # the plug-in learner learns (81 -> 74 cm)
    log = read_log(plug)
    status = log["/fcc/antx/status"].messages
    table = [m for m in status if m["state"] == "table"]
    assert table and {m["controller"] for m in table} == {"tiny-passthrough"}
    calls = [m["internals"]["calls"] for m in table]
    assert calls == sorted(calls) and calls[0] > 0
    span = table[-1]["t"] - table[0]["t"]
    assert (calls[-1] - calls[0]) / span == pytest.approx(100.0, rel=0.05)  # 100 Hz
    assert table[-1]["internals"]["mass"] == pytest.approx(
        yaml.safe_load((REPO / "learnfly" / "vehicles" / "antx.yaml").read_text())
        ["physics"]["mass"])
    stops = [m for m in log["/iteration"].messages if m["phase"] == "stop"]
    assert {m["algorithm"] for m in stops} == {"p-ilc"}

"""The import rules of the three peers over one vocabulary (an ast scan of every module).

* ``learnfly`` imports nothing else of the repository;
* ``fcu_sim`` and ``fcc`` import ``learnfly`` (and themselves) only;
* ``gcs`` imports ``learnfly``, and ``fcc`` / ``fcu_sim`` only from its arena modules:
  ``gcs/inprocess.py``, which composes every core in one process, and
  ``gcs/batch_runner.py``, which flies a mission's learning trials for many simulated
  vehicles at once on ``fcu_sim.batch`` (it stands in for the arena: the simulator is its
  vehicle, there is no FCC or MAVLink to talk through);
* ``studies`` and ``benchmarks`` may import anything.

Lazy imports inside functions count as imports. A second test imports every FCC module with
``fcu_sim`` and ``numba`` made unimportable: the FCC must run next to a real PX4 without the
simulator installed.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("learnfly", "fcu_sim", "fcc", "gcs", "studies", "benchmarks", "tests")
ALLOWED = {
    "learnfly": {"learnfly"},
    "fcu_sim": {"learnfly", "fcu_sim"},
    "fcc": {"learnfly", "fcc"},
    "gcs": {"learnfly", "gcs"},
}
ARENA_MODULES = {"gcs/inprocess.py", "gcs/batch_runner.py"}  # may compose fcu_sim, fcc


def imported_packages(path: Path) -> list[tuple[int, str]]:
    """``(line, top-level package)`` of every import of a repository package in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        out += [(node.lineno, n.split(".")[0]) for n in names if n.split(".")[0] in PACKAGES]
    return out


def violations(root: Path = ROOT) -> list[str]:
    bad = []
    for package, allowed in ALLOWED.items():
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            extra = {"fcc", "fcu_sim"} if rel in ARENA_MODULES else set()
            for line, name in imported_packages(path):
                if name not in allowed | extra:
                    bad.append(f"{rel}:{line} imports {name} ({package} may import "
                               f"{', '.join(sorted(allowed | extra))})")
    return bad


def test_import_rules_hold():
    assert violations() == []


def test_the_scan_sees_a_violation(tmp_path):
    """The scan itself: a forbidden lazy import in a function is found."""
    (tmp_path / "fcc").mkdir()
    (tmp_path / "fcc" / "bad.py").write_text("def f():\n    from fcu_sim.harness import X\n")
    (tmp_path / "learnfly").mkdir()
    (tmp_path / "learnfly" / "bad.py").write_text("import gcs.review\n")
    for p in ("fcu_sim", "gcs"):
        (tmp_path / p).mkdir()
    found = violations(tmp_path)
    assert found == ["learnfly/bad.py:1 imports gcs (learnfly may import learnfly)",
                     "fcc/bad.py:2 imports fcu_sim (fcc may import fcc, learnfly)"]


BLOCKER = """
import importlib.abc, pkgutil, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('fcu_sim', 'numba'):
            raise ImportError(f'{name} is not installed next to a real PX4')
        return None
sys.meta_path.insert(0, Block())
import fcc, learnfly
names = []
for pkg in (fcc, learnfly):
    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):
        importlib.import_module(m.name)
        names.append(m.name)
import fcc.process
fcc.process.parse_args(['--vehicle', 'antx'])
print(len(names))
"""


@pytest.mark.timeout(120)
def test_fcc_runs_without_the_simulator():
    out = subprocess.run([sys.executable, "-c", BLOCKER], cwd=ROOT, capture_output=True,
                         text=True, timeout=110)
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.split()[-1]) >= 15  # every module of fcc/ and learnfly/ imported

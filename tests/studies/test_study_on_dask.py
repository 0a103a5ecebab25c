"""A study run as its CLI (``python -m studies.table_9_2``) on a real Dask cluster gives the
numbers of the local run. Run as ``-m``, the study's functions live in ``__main__``, which a
worker cannot import: the study must hand Dask its importable copy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.dask_kit import local_cluster

REPO = Path(__file__).resolve().parents[2]


def _study(*args: str) -> list[str]:
    out = subprocess.run([sys.executable, "-m", "studies.table_9_2", "--plants", "4",
                          "--repeats", "1", *args], cwd=REPO, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return [line for line in out.stdout.splitlines() if "wall" not in line]


@pytest.mark.timeout(180)
def test_table_9_2_cli_on_a_local_cluster_equals_the_local_run():
    pytest.importorskip("distributed")
    local = _study("--workers", "1")
    with local_cluster(2) as cluster:
        remote = _study("--scheduler", cluster.scheduler_address)
    assert any("S-ILC" in line for line in local)
    assert remote == local

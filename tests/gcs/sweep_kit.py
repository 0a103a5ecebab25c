"""A sweep mission file for tests: ``missions/sweep_antx.yaml`` with its ``sweep:`` section
changed (shared by the full and the batched sweep tests)."""

from __future__ import annotations

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "missions" / "sweep_antx.yaml"


def sweep_mission(tmp_path: Path, **sweep) -> Path:
    """``sweep_antx.yaml`` with ``sweep`` merged into its ``sweep:`` section, in ``tmp_path``."""
    data = yaml.safe_load(SWEEP.read_text())
    data["sweep"] |= sweep
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(data))
    return p

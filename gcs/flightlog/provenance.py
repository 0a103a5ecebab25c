"""The ``/provenance`` record: what a run was made of, so the log stands alone.

:func:`collect` gathers the mission file as flown, each vehicle's file(s), profile and PX4
parameter snapshot, the ``learnfly`` version and the git revision of the checkout the
code runs from (``None`` outside a git checkout). The session writes it once, at the
start: ``flog.log_provenance(t, collect(mission_path, [(vehicle, profile)], seed=0))``.
"""

from __future__ import annotations

import importlib.metadata
import subprocess
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import learnfly
from learnfly.config import load_yaml
from learnfly.vehicle import VEHICLE_DIR, load_description

ROOT = Path(learnfly.__file__).resolve().parents[1]  # the checkout (or site-packages)


def _git(*args: str) -> str | None:
    if not (ROOT / ".git").exists():  # a directory, or a file in a worktree
        return None
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                             text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def git_state() -> tuple[str | None, bool | None]:
    """``(revision, dirty)`` of the checkout the code runs from; ``(None, None)`` if none."""
    rev = _git("rev-parse", "HEAD")
    if not rev:
        return None, None
    status = _git("status", "--porcelain", "--untracked-files=no")
    return rev, None if status is None else bool(status)


def _shown(path: Path) -> str:
    """A path relative to the checkout when inside it (no machine path in the log)."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def vehicle_files(name: str) -> list[Path]:
    """The vehicle's file, then the file it ``extends`` (if any)."""
    path = Path(name) if Path(name).suffix else VEHICLE_DIR / f"{name}.yaml"
    files = [path]
    base = load_yaml(path).get("extends")
    if isinstance(base, str):
        files.append(VEHICLE_DIR / f"{base}.yaml")
    return files


def vehicle_record(name: str, profile: str | None) -> dict[str, Any]:
    """Profile applied, file texts and PX4 parameter snapshot of one vehicle."""
    desc = load_description(name, profile)
    return {"profile": desc.profile,
            "files": [{"path": _shown(p), "text": p.read_text()} for p in vehicle_files(name)],
            "px4_params": {k: float(v) for k, v in desc.param_store().snapshot().items()}}


def collect(mission_path: str | Path | None, vehicles: Iterable[tuple[str, str | None]],
            **run: Any) -> dict[str, Any]:
    """The ``/provenance`` payload (without ``t``; schema ``learnfly.Provenance``).

    Parameters
    ----------
    mission_path : the mission file flown (its text is stored), or None.
    vehicles : ``(name, profile)`` of every vehicle; profile None = the file's default.
    **run : how the session ran it (``link="inprocess"``, ``seed=0``, ...), stored under
        ``run`` as given (JSON values).

    Raises
    ------
    ValueError
        if one vehicle name comes twice with different profiles.
    """
    out: dict[str, Any] = {}
    for name, profile in vehicles:
        rec = vehicle_record(name, profile)
        if name in out and out[name]["profile"] != rec["profile"]:
            raise ValueError(f"provenance: vehicle {name!r} given with profiles "
                             f"{out[name]['profile']!r} and {rec['profile']!r}")
        out[name] = rec
    rev, dirty = git_state()
    mp = None if mission_path is None else Path(mission_path)
    return {"project_version": importlib.metadata.version("learnfly"),
            "git_revision": rev, "git_dirty": dirty,
            "mission_file": None if mp is None else str(mission_path),
            "mission_text": None if mp is None else mp.read_text(),
            "vehicles": out, "run": run}

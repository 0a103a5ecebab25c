"""Supervision shared by the arena's processes (issue 14, item 4).

* :class:`ParentWatch`: a spawned child (``--parent-pid PID``, passed by
  :mod:`gcs.launcher`) notices that the ``gcs`` that started it is gone (``kill -9`` of
  ``gcs fly``): its direct parent changed (re-parented to init or a sub-reaper), or, when
  ``PID`` is not its parent, that process no longer exists.
* :class:`OrphanExit`: what a child does then, as a pure decision on what it observes:
  keep going while the vehicle still flies (the FCC's GCS-lost hold and land, the FCU's
  failsafes), exit once it has been disarmed on the ground for ``linger`` wall seconds,
  and exit anyway after ``max_wall`` wall seconds (nobody is left to stop it).
* :func:`describe_exit`: a child's exit code in words (``killed by SIGKILL``).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
from dataclasses import dataclass


class ParentWatch:
    """``gone()`` is True once process ``pid`` (the spawning GCS) has died."""

    def __init__(self, pid: int):
        self.pid = pid
        self.direct = os.getppid() == pid

    def gone(self) -> bool:
        if self.direct:
            return os.getppid() != self.pid
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:  # alive, someone else's
            return False
        return False


def parent_pid(text: str) -> int:
    """argparse type of ``--parent-pid``: a positive process id."""
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a process id (> 0)")
    return v


def add_parent_option(p: argparse.ArgumentParser) -> None:
    """The ``--parent-pid`` option, documented alike in every process."""
    p.add_argument("--parent-pid", type=parent_pid, default=None, metavar="PID",
                   help="exit when process PID (the gcs that spawned this one) is gone: once "
                        "the vehicle is disarmed on the ground, at the latest after "
                        f"{OrphanExit.max_wall:g} s of wall time")


@dataclass
class OrphanExit:
    """When an orphaned child exits: ``update(wall, grounded)`` -> True = exit now.

    ``grounded`` is the child's view of the vehicle (disarmed and on the ground; None when
    it cannot tell, e.g. the mocap, which exits when the truth stops instead)."""

    max_wall: float = 60.0  # s of wall after the parent died
    linger: float = 2.0  # s of wall grounded before exiting (the last heartbeats go out)
    since: float = math.nan  # wall time the parent was found gone
    grounded_since: float = math.nan

    def update(self, wall: float, grounded: bool | None) -> bool:
        if math.isnan(self.since):
            self.since = wall
        if not grounded:
            self.grounded_since = math.nan
        elif math.isnan(self.grounded_since):
            self.grounded_since = wall
        return wall - self.grounded_since >= self.linger or wall - self.since >= self.max_wall


def describe_exit(code: int | None) -> str:
    """A child's return code in words: ``exited with code 1``, ``killed by SIGKILL``."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


__all__ = ["OrphanExit", "ParentWatch", "add_parent_option", "describe_exit", "parent_pid"]

"""Supervision (issue 14, item 4): ``kill -9`` of a spawned process mid-trial. ``gcs fly
--spawn`` names the dead process in one line within 5 s, lands through what is left,
exits non-zero within 30 s and leaves no process of its arena running.

Wall-time bounds are the acceptance here (a person waits on them); the flight itself is a
real ``gcs fly --spawn`` at --speed 2 on free ports.
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.arena_kit import alive
from tests.ports import ArenaPorts

REPO = Path(__file__).resolve().parents[2]
CHILDREN = ("mocap", "fcu_sim", "fcc")


def read_until(proc, text: str, timeout: float, lines: list[str]) -> float | None:
    """Read ``proc``'s output into ``lines`` until one contains ``text``: the wall time it
    came (None: not within ``timeout`` or the output ended)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ready, _, _ = select.select([proc.stdout], [], [], 0.2)
        if not ready:
            continue
        line = proc.stdout.readline()
        if not line:
            return None
        lines.append(line)
        if text in line:
            return time.monotonic()
    return None


@pytest.mark.timeout(240)
@pytest.mark.parametrize("victim", CHILDREN)
def test_kill_a_child_mid_trial_is_named_landed_and_cleaned_up(tmp_path, victim):
    ports = ArenaPorts.probe()
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "fly", "missions/eight_antx_silc.yaml", "--spawn",
         "--speed", "2", *ports.gcs_args(), "--out", str(run)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    lines: list[str] = []
    pids: dict[str, int] = {}
    try:
        assert read_until(proc, "trial j = 0: flying", 150.0, lines), "".join(lines)
        pids = json.loads((run / "pids.json").read_text())
        t_kill = time.monotonic()
        os.kill(pids[victim], signal.SIGKILL)
        t_named = read_until(proc, f"{victim} (pid {pids[victim]}) killed by SIGKILL", 30.0,
                             lines)
        code = proc.wait(60.0)
        t_exit = time.monotonic()
        rest = proc.stdout.read()
        lines.append(rest)
        left = [n for n in CHILDREN if alive(pids[n])]
        out = "".join(lines)
        named = math.inf if t_named is None else t_named - t_kill
        print(f"kill -9 {victim}: named after {named:.1f} s, gcs fly exited "
              f"{code} after {t_exit - t_kill:.1f} s, left running: {left}\n{out[-1500:]}")
        assert named < 5.0
        assert code == 1 and t_exit - t_kill < 30.0
        assert "arena lost" in out and not left
        if victim == "fcc":  # the FCU's own failsafe landed it, seen on the truth
            assert "landed through the FCU's failsafe" in out
    finally:
        if proc.poll() is None:
            proc.kill()
        for n in CHILDREN:
            if n in pids and alive(pids[n]):
                os.kill(pids[n], signal.SIGKILL)

"""A real ``kill -9`` of a process writing the log: the file opens and lost ≤ 0.25 s.

The child (``kill_child.py``) logs the synthetic run at 10x real time and prints, after
every truth sample, the newest sim time it has handed to the writer. The parent kills it
with SIGKILL once it has reported a seeded random sim time, drains what it printed, and
compares with what :func:`read_log` recovers. Loss = reported - recovered sim time.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from gcs.flightlog import read_log

CHILD = Path(__file__).with_name("kill_child.py")
WAIT = 60.0  # s, bound on any wait for the child (imports on a busy 2-core machine)


def _run_until(run_dir: Path, t_kill: float, sig: int) -> float:
    """Start the child, send ``sig`` once it reports t >= t_kill; return the newest t."""
    p = subprocess.Popen([sys.executable, "-u", str(CHILD), str(run_dir), "10"],
                         stdout=subprocess.PIPE, text=True)
    lines: queue.Queue[str | None] = queue.Queue()

    def pump() -> None:
        for line in p.stdout:
            lines.put(line)
        lines.put(None)

    th = threading.Thread(target=pump, daemon=True)
    th.start()
    last = -1.0
    try:
        while last < t_kill:
            line = lines.get(timeout=WAIT)
            assert line is not None, f"child ended before t = {t_kill} (rc {p.poll()})"
            if line[0].isdigit():
                last = float(line)
        os.kill(p.pid, sig)
        p.wait(timeout=WAIT)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    th.join(timeout=WAIT)
    while not lines.empty():  # what the child printed before the signal landed
        line = lines.get()
        if line and line[0].isdigit():
            last = max(last, float(line))
    return last


def test_kill_9_loses_at_most_a_quarter_second(tmp_path):
    rng = np.random.default_rng(9)
    losses = []
    for i, t_kill in enumerate(rng.uniform(1.5, 4.5, 3)):
        d = tmp_path / f"k{i}"
        reported = _run_until(d, float(t_kill), signal.SIGKILL)
        log = read_log(d / "run.mcap")
        assert not log.complete  # no summary: killed
        assert log.n_messages > 0 and log.last_log_time_ns is not None
        loss = reported - log.last_log_time_ns / 1e9
        losses.append(loss)
        assert -1e-9 <= loss <= 0.25, (t_kill, reported, loss, log.error)
    print(f"kill -9 losses (sim s): {[round(x, 4) for x in losses]}")


def test_sigterm_closes_cleanly(tmp_path):
    reported = _run_until(tmp_path, 1.0, signal.SIGTERM)
    log = read_log(tmp_path / "run.mcap")
    assert log.complete and log.error is None
    assert log.last_log_time_ns / 1e9 >= reported - 1e-9
    assert "run_end" in log.metadata

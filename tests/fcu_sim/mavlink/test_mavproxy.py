"""Acceptance 4: MAVProxy (PyPI ``mavproxy``) connects to the GCS link, shows the flight
mode and downloads the parameter list."""

from __future__ import annotations

import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

pytest.importorskip("MAVProxy")

INSTANCE = 37


def _reader(stream, q):
    for line in stream:
        q.put(line)


def wait_line(q, pattern: str, timeout: float, seen: list) -> str | None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            line = q.get(timeout=0.2)
        except queue.Empty:
            continue
        seen.append(line)
        if pattern in line:
            return line
    return None


@contextmanager
def mavproxy(gcs_port: int, cwd: Path):
    """A real MAVProxy on fcu-sim's GCS link: ``(proc, lines queue, seen lines)``; stopped
    on leaving."""
    exe = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent)) or "mavproxy.py"
    proc = subprocess.Popen(
        [exe, f"--master=udpin:127.0.0.1:{gcs_port}", "--nowait", f"--state-basedir={cwd}"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=cwd, env={**os.environ, "MAVLINK20": "1"})
    q: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(proc.stdout, q), daemon=True).start()
    try:
        yield proc, q, []
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.mark.timeout(180)
def test_mavproxy_shows_mode_and_parameters(fcu_sim, tmp_path):
    sim = fcu_sim(INSTANCE, "--no-zenoh")
    with mavproxy(sim.ports.gcs, tmp_path) as (proc, q, seen):
        assert wait_line(q, f"Detected vehicle {INSTANCE + 1}:1", 30, seen), "".join(seen)
        assert wait_line(q, "Mode LOITER", 10, seen), "".join(seen)  # PX4 Hold
        line = wait_line(q, "Received", 40, seen)
        assert line and "parameters" in line, "".join(seen)
        n = int(line.split()[1])
        from learnfly.px4 import DECLARATIONS

        assert n == len(DECLARATIONS)  # every parameter of the ParamStore
        proc.stdin.write("param show MPC_XY_P\n")
        proc.stdin.flush()
        line = wait_line(q, "MPC_XY_P", 10, seen)
        assert line and float(line.split()[-1]) == pytest.approx(0.9), "".join(seen)
        proc.stdin.write("param set MPC_XY_P 0.7\n")
        proc.stdin.flush()
        # the set is asynchronous (MAVProxy sends PARAM_SET and waits for the PARAM_VALUE
        # echo): show until the new value is there; the deadline only bounds the wait
        deadline = time.monotonic() + 60.0
        while True:
            proc.stdin.write("param show MPC_XY_P\n")
            proc.stdin.flush()
            line = wait_line(q, "MPC_XY_P", 2, seen)
            if line and float(line.split()[-1]) == pytest.approx(0.7):
                break
            assert time.monotonic() < deadline, "".join(seen)
            time.sleep(0.25)
        assert not any("fence breach" in s for s in seen)
        print("".join(seen))

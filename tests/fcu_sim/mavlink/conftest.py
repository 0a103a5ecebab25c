"""Fixtures: a real ``fcu-sim`` subprocess per test, on ports the OS says are free.

The ``--instance`` a test passes only sets the system id (1 + i) and the Zenoh name
(``<vehicle>_i``); every UDP port comes from :class:`tests.ports.ArenaPorts` (``sim.ports``:
the API link where a client listens is ``sim.ports.api``, the GCS link ``sim.ports.gcs``
unless the test passes ``--gcs-port``), so two suites on one host never collide. The
process is stopped with SIGINT and must exit 0; its stderr is kept for assertions and
printed on failure.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.ports import ArenaPorts

os.environ.setdefault("MAVLINK20", "1")

REPO = Path(__file__).resolve().parents[3]


class FcuSim:
    def __init__(self, instance: int, args: list[str], log_path: Path):
        self.instance = instance
        self.ports = ArenaPorts.probe()
        own_gcs = "--gcs-port" in args or any(a.startswith("--gcs-port=") for a in args)
        own_log = any(a == "--log-dir" or a.startswith("--log-dir=") for a in args)
        log_dir = [] if own_log else ["--log-dir", str(log_path.parent / f"ulog_{instance}")]
        self.args = self.ports.fcu_args(gcs=not own_gcs) + log_dir + args
        self.log_path = log_path
        self.proc: subprocess.Popen | None = None

    def start(self, ready_timeout: float = 30.0) -> FcuSim:
        cmd = [sys.executable, "-m", "fcu_sim", "--instance", str(self.instance), *self.args]
        self._log = open(self.log_path, "w")  # noqa: SIM115 -- closed in stop()
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=self._log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + ready_timeout
        while time.monotonic() < deadline:
            if "running " in self.log():
                return self
            if self.proc.poll() is not None:
                raise RuntimeError(f"fcu-sim exited early ({self.proc.returncode}):\n"
                                   f"{self.log()}")
            time.sleep(0.05)
        raise RuntimeError(f"fcu-sim did not start in {ready_timeout} s:\n{self.log()}")

    def log(self) -> str:
        return self.log_path.read_text() if self.log_path.exists() else ""

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 15.0) -> int:
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def fcu_sim(tmp_path, request):
    """Factory: ``fcu_sim(instance, *args)`` starts a process; all are stopped at the end
    and each must have exited cleanly (0)."""
    started: list[FcuSim] = []

    def start(instance: int, *args: str) -> FcuSim:
        sim = FcuSim(instance, list(args), tmp_path / f"fcu_sim_{instance}.log")
        started.append(sim)
        return sim.start()

    yield start
    codes = [s.stop() for s in started]
    for s, code in zip(started, codes, strict=True):
        print(f"---- fcu-sim --instance {s.instance} log ----\n{s.log()}")  # shown on failure
        assert code == 0, f"fcu-sim --instance {s.instance} exited {code}"

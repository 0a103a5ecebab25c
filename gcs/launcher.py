"""Starts and stops the other processes of a SITL flight: the arena's mocap system and
Zenoh hub (``gcs mocap``), the autopilot (``fcu-sim``) and the companion computer
(``fcc``), each with its log in the run directory. The GCS runs in the calling process."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger("gcs")


@dataclass
class Spawned:
    name: str
    proc: subprocess.Popen
    log_path: Path


@dataclass
class Launcher:
    """``with Launcher(run_dir, vehicle, ...) as l:`` starts fcu-sim then fcc."""

    run_dir: Path
    vehicle: str
    profile: str | None = None
    speed: float = 1.0
    seed: int = 0
    instance: int = 0
    zenoh: str = "tcp/127.0.0.1:7447"
    fcu_extra: list[str] = field(default_factory=list)
    arena: str = "flyart"
    children: list[Spawned] = field(default_factory=list)

    def _spawn(self, name: str, args: list[str]) -> Spawned:
        path = self.run_dir / f"{name}.log"
        f = open(path, "w")  # noqa: SIM115 - owned by the child for its lifetime
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen([sys.executable, "-m", *args], stdout=f, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
        log.info("started %s (pid %d), log %s", name, proc.pid, path)
        child = Spawned(name, proc, path)
        self.children.append(child)
        return child

    def start(self) -> Launcher:
        self._spawn("mocap", ["gcs.mocap_process", "--arena", self.arena, "--listen",
                              self.zenoh, "--vehicle", self.vehicle, "--seed",
                              str(self.seed + 1)])
        fcu = ["fcu_sim", "--vehicle", self.vehicle, "--instance", str(self.instance),
               "--speed", f"{self.speed:g}", "--seed", str(self.seed), "--vision", "mavlink",
               "--zenoh-connect", self.zenoh, "--setpoint-delay", "vehicle",
               "--name", self.vehicle, *self.fcu_extra]
        if self.profile:
            fcu += ["--profile", self.profile]
        self._spawn("fcu_sim", fcu)
        self._spawn("fcc", ["fcc.process", "--vehicle", self.vehicle, "--fcu",
                            f"udpin://127.0.0.1:{14540 + self.instance}", "--zenoh-connect",
                            self.zenoh, "--speed", f"{self.speed:g}"])
        (self.run_dir / "pids.json").write_text(json.dumps(
            {c.name: c.proc.pid for c in self.children} | {"gcs": os.getpid()}))
        return self

    def check(self) -> None:
        """Raise if a child died, with the end of its log."""
        for c in self.children:
            if c.proc.poll() is not None:
                tail = c.log_path.read_text()[-2000:]
                raise RuntimeError(f"{c.name} exited with code {c.proc.returncode}; the end "
                                   f"of {c.log_path}:\n{tail}")

    def stop(self, timeout: float = 10.0) -> None:
        for c in reversed(self.children):
            if c.proc.poll() is None:
                c.proc.send_signal(signal.SIGTERM)
        end = time.monotonic() + timeout
        for c in reversed(self.children):
            try:
                c.proc.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop on SIGTERM: killing it", c.name)
                c.proc.kill()
                c.proc.wait()

    def __enter__(self) -> Launcher:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

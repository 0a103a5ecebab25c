"""Starts, watches and stops the other processes of a SITL flight: the arena's mocap
system and Zenoh hub (``gcs mocap``), the autopilot (``fcu-sim``) and the companion
computer (``fcc``), each with its log in the run directory. The GCS runs in the calling
process.

Supervision (issue 14, item 4): :meth:`Launcher.start` starts a watcher thread that polls
the children every 0.25 s and prints one line naming a dead one at once (``gcs: fcu_sim
(pid 123) killed by SIGKILL``); :meth:`Launcher.check` then raises
:class:`gcs.process.ArenaLostError` in the mission's thread. Every child gets
``--parent-pid`` (this process) and exits by itself, after landing, if the GCS dies.

On several hosts (docs/multi-host.md) the children's addresses are fields: ``zenoh`` (the
hub's endpoint), ``fcu_host`` (where fcu-sim binds its MAVLink links), ``fcc_host`` (where
the FCC listens for the API link), ``allow_remote`` (passed to every child) and ``prefix``
(a command to run a child under, e.g. ``ip netns exec NS``).
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from gcs.arena import load_arena
from learnfly.supervision import describe_exit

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
    api_port: int | None = None  # the FCC listens, fcu-sim sends (default 14540 + instance)
    fcc_port: int | None = None  # the FCC on fcu-sim's onboard link instead (gcs up: 14030+i)
    arena: str = "flyart"
    lockstep: bool = False  # every child on the arena's lockstep clock
    start_at: tuple[float, float] = (0.0, 0.0)  # where the vehicle stands at t = 0
    mocap: bool = True  # start gcs mocap (a fleet starts it once, for every vehicle)
    tracked: list[str] = field(default_factory=list)  # the mocap's vehicles (default: ours)
    secret: Path | None = None  # the arena secret file (issue 15): each child gets --secret
    fcu_host: str = "127.0.0.1"  # fcu-sim's MAVLink bind address (--bind)
    fcc_host: str = "127.0.0.1"  # where the FCC listens for the API link (--api-host, --fcu)
    allow_remote: bool = False  # addresses off loopback: every child gets --allow-remote
    prefix: dict[str, list[str]] = field(default_factory=dict)  # child name -> command prefix
    children: list[Spawned] = field(default_factory=list)
    dead: Spawned | None = None  # the first child found dead by the watcher
    say: object = None  # callable(text) for the one-line death notice (default: stderr)
    _stop_watch: threading.Event = field(default_factory=threading.Event)

    def _spawn(self, name: str, args: list[str]) -> Spawned:
        path = self.run_dir / f"{name}.log"
        f = open(path, "w")  # noqa: SIM115 - owned by the child for its lifetime
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        proc = subprocess.Popen([*self.prefix.get(name, []), sys.executable, "-m", *args],
                                stdout=f, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
        log.info("started %s (pid %d), log %s", name, proc.pid, path)
        child = Spawned(name, proc, path)
        self.children.append(child)
        return child

    @property
    def _parent(self) -> list[str]:
        """Every child exits (after landing) when this process dies: ``--parent-pid``."""
        return ["--parent-pid", str(os.getpid())] + \
            (["--secret", str(self.secret)] if self.secret is not None else []) + \
            (["--allow-remote"] if self.allow_remote else [])

    def commands(self) -> dict[str, list[str]]:
        """Each child's ``python -m`` arguments, by name, in start order."""
        ls = ["--lockstep"] if self.lockstep else []
        out = {}
        if self.mocap:
            tracked = [a for v in self.tracked or [self.vehicle] for a in ("--vehicle", v)]
            out["mocap"] = ["gcs.mocap_process", "--arena", self.arena, "--listen",
                            self.zenoh, *tracked, "--seed", str(self.seed + 1), *ls,
                            *self._parent]
        api = self.api_port if self.api_port is not None else 14540 + self.instance
        geo = load_arena(self.arena)  # fcu-sim's geodetic origin: the arena file's
        fcu = ["fcu_sim", "--vehicle", self.vehicle, "--instance", str(self.instance),
               "--api-port", str(api), "--bind", self.fcu_host, "--api-host", self.fcc_host,
               *(["--onboard-port", str(self.fcc_port)] if self.fcc_port is not None else []),
               "--speed", f"{self.speed:g}", "--seed", str(self.seed), "--vision", "mavlink",
               "--zenoh-connect", self.zenoh, "--setpoint-delay", "vehicle",
               "--name", self.vehicle, f"--start={self.start_at[0]:g},{self.start_at[1]:g}",
               f"--origin={geo.lat_deg!r},{geo.lon_deg!r},{geo.alt_m!r}",
               "--log-dir", str(Path(self.run_dir) / "ulog"),  # the onboard ULogs, per run
               *ls, *self._parent, *self.fcu_extra]
        if self.profile:
            fcu += ["--profile", self.profile]
        out["fcu_sim"] = fcu
        out["fcc"] = ["fcc.process", "--vehicle", self.vehicle, "--fcu",
                      f"udpin://{self.fcc_host}:{self.fcc_port or api}", "--zenoh-connect",
                      self.zenoh, "--speed", f"{self.speed:g}", "--arena",
                      str(geo.source), *ls, *self._parent]
        return out

    def mavlink_ports(self) -> dict[str, int | None]:
        """fcu-sim's MAVLink destination ports as started: ``api`` (MAVSDK's), ``gcs``
        (QGroundControl's; None with ``--no-gcs-link``), ``fcc`` (where the FCC listens)."""
        api = self.api_port if self.api_port is not None else 14540 + self.instance
        gcs: int | None = 14550
        extra = list(self.fcu_extra)
        for k, arg in enumerate(extra):  # --gcs-port N or --gcs-port=N: the last one counts
            if arg == "--no-gcs-link":
                gcs = None
            elif arg.startswith("--gcs-port=") and gcs is not None:
                gcs = int(arg.split("=", 1)[1])
            elif arg == "--gcs-port" and k + 1 < len(extra) and gcs is not None:
                gcs = int(extra[k + 1])
        return {"api": api, "gcs": gcs, "fcc": self.fcc_port or api}

    def start(self) -> Launcher:
        for name, args in self.commands().items():
            self._spawn(name, args)
        (self.run_dir / "pids.json").write_text(json.dumps(
            {c.name: c.proc.pid for c in self.children} | {"gcs": os.getpid()}))
        threading.Thread(target=self._watch, name="launcher-watch", daemon=True).start()
        return self

    def _watch(self) -> None:
        while not self._stop_watch.wait(0.25):
            for c in self.children:
                if c.proc.poll() is not None and not self._stop_watch.is_set():
                    self.dead = c
                    say = self.say or (lambda text: print(text, file=sys.stderr, flush=True))
                    say(f"gcs: {c.name} (pid {c.proc.pid}) {describe_exit(c.proc.returncode)}"
                        f"; its log: {c.log_path}")
                    return

    def check(self) -> None:
        """Raise :class:`gcs.process.ArenaLostError` if a child died (the end of its log
        is in the message when it died within its first minute: a start-up failure)."""
        from gcs.process import ArenaLostError

        for c in self.children:
            if c.proc.poll() is not None:
                text = f"{c.name} (pid {c.proc.pid}) {describe_exit(c.proc.returncode)}"
                if c.proc.returncode > 0:
                    text += f"; the end of {c.log_path}:\n{c.log_path.read_text()[-2000:]}"
                raise ArenaLostError(c.name, text)

    def stop(self, timeout: float = 10.0) -> None:
        self._stop_watch.set()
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

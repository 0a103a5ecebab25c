"""fcu-sim's onboard log: one ULog file per arming, as PX4's logger with its default
``SDLOG_MODE`` 0 (from arming until disarm), in PX4's layout
``<log dir>/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` (UTC of the arming).

Logged, at PX4's default-profile intervals (``logged_topics.cpp``), in sim time: the
estimate (``vehicle_local_position``, 10 Hz; ``vehicle_attitude``, 20 Hz), the true state
(``vehicle_local_position_groundtruth``, 10 Hz, as PX4 SITL logs it), the four motor outputs
(``actuator_outputs``, 10 Hz, PWM as SERVO_OUTPUT_RAW), the arming and navigation state
(``vehicle_status``, 2 Hz); every STATUSTEXT as a logged string; the parameters at
arming. Each topic carries a subset of the PX4 message's fields, with PX4's names and
units. Bounded: a file stops growing at ``max_file_bytes`` (a logged string says so) and
the oldest logs are deleted before a new one would take the directory past
``max_dir_bytes``. Wall time is used only to name the file.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from fcu_sim.ulog import Topic, UlogWriter
from learnfly.px4 import DECLARATIONS, NavState

MAX_FILE_BYTES = 16 * 2**20
MAX_DIR_BYTES = 64 * 2**20
FLUSH_PERIOD = 1.0  # s of sim time between flushes (a killed process loses at most this)

# PX4 vehicle_status.nav_state values (msg/vehicle_status.msg, v1.14)
PX4_NAV_STATE = {NavState.MANUAL: 0, NavState.ALTCTL: 1, NavState.POSCTL: 2,
                 NavState.AUTO_MISSION: 3, NavState.AUTO_LOITER: 4, NavState.AUTO_RTL: 5,
                 NavState.ACRO: 10, NavState.DESCEND: 12, NavState.OFFBOARD: 14,
                 NavState.STABILIZED: 15, NavState.AUTO_TAKEOFF: 17, NavState.AUTO_LAND: 18,
                 NavState.ORBIT: 21}

_POSITION = (("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
             ("bool", "xy_valid"), ("bool", "z_valid"), ("bool", "v_xy_valid"),
             ("bool", "v_z_valid"), ("float", "x"), ("float", "y"), ("float", "z"),
             ("float", "vx"), ("float", "vy"), ("float", "vz"), ("float", "heading"))
TOPICS = (
    Topic("vehicle_local_position", _POSITION, 0.1),
    Topic("vehicle_local_position_groundtruth", _POSITION, 0.1),
    Topic("vehicle_attitude", (("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                               ("float[4]", "q")), 0.05),
    Topic("actuator_outputs", (("uint64_t", "timestamp"), ("uint32_t", "noutputs"),
                               ("float[16]", "output")), 0.1),
    Topic("vehicle_status", (("uint64_t", "timestamp"), ("uint8_t", "arming_state"),
                             ("uint8_t", "nav_state")), 0.5),
)


def default_log_dir(sysid: int) -> Path:
    """Where ``fcu-sim`` logs without ``--log-dir``: ``<tmp>/fcu-sim-<sysid>/log``, kept
    across runs of the same system id (as PX4 SITL's ``rootfs/log``)."""
    return Path(tempfile.gettempdir()) / f"fcu-sim-{sysid}" / "log"


@dataclass(frozen=True)
class LogFile:
    path: Path
    size: int
    time_utc: int  # the file's modification time, s since 1970 (PX4's LOG_ENTRY.time_utc)


def list_logs(log_dir: Path) -> list[LogFile]:
    """The ``*/*.ulg`` files of ``log_dir``, oldest first (the names sort by time)."""
    out = []
    for p in sorted(log_dir.glob("*/*.ulg")):
        try:
            st = p.stat()
        except OSError:
            continue  # deleted meanwhile
        out.append(LogFile(p, st.st_size, int(st.st_mtime)))
    return out


def erase_logs(log_dir: Path) -> int:
    """Delete every log (``*/*.ulg``; nothing else) and the empty date folders; the count."""
    n = 0
    for log in list_logs(log_dir):
        log.path.unlink(missing_ok=True)
        n += 1
    for d in log_dir.glob("*/"):
        try:
            d.rmdir()
        except OSError:
            pass  # not empty: something that is not ours
    return n


def _pwm(m: float, armed: bool) -> float:
    return 1000.0 + 1000.0 * float(np.clip(m, 0.0, 1.0)) if armed else 900.0


class FlightRecorder:
    """Opens a ULog file at arming, logs while armed, closes it at disarm. ``update`` is
    called every I/O tick with sim time ``t`` and wall time ``wall`` (Unix s)."""

    def __init__(self, log_dir: Path, max_file_bytes: int = MAX_FILE_BYTES,
                 max_dir_bytes: int = MAX_DIR_BYTES, sys_name: str = "fcu-sim"):
        self.log_dir = Path(log_dir)
        self.max_file_bytes = max_file_bytes
        self.max_dir_bytes = max_dir_bytes
        self.sys_name = sys_name
        self.path: Path | None = None
        self.files_written = 0
        self._file: IO[bytes] | None = None
        self._w: UlogWriter | None = None
        self._next: dict[str, float] = {}
        self._flushed = -math.inf
        self._full = False

    @property
    def recording(self) -> bool:
        return self._w is not None

    def update(self, sim, t: float, wall: float) -> None:
        armed = bool(sim.commander.armed)
        if armed and self._w is None:
            self._open(sim, t, wall)
        if self._w is None:
            return
        if not self._full:
            for topic in TOPICS:
                if t + 1e-9 >= self._next[topic.name]:
                    self._next[topic.name] += topic.interval * max(
                        1, math.floor((t - self._next[topic.name]) / topic.interval) + 1)
                    self._w.data(topic.name, _sample(topic.name, sim, round(t * 1e6)))
            if self._w.size > self.max_file_bytes:
                self._full = True
                self._w.text(4, round(t * 1e6), "log size limit reached: logging stopped")
        if not armed:
            self.close()
        elif t - self._flushed >= FLUSH_PERIOD:
            self._flushed = t
            self._file.flush()

    def text(self, t: float, severity: int, text: str) -> None:
        """A STATUSTEXT (MAVLink severity 0-7 = ULog level) as a logged string."""
        if self._w is not None and not self._full:
            self._w.text(severity, round(t * 1e6), text)

    def flush(self) -> None:
        """Write what is buffered of the file being recorded (its size is then true)."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
        self._file = self._w = None

    # ---- one file -----------------------------------------------------------------------
    def _open(self, sim, t: float, wall: float) -> None:
        self._prune()
        stamp = time.gmtime(wall)
        folder = self.log_dir / time.strftime("%Y-%m-%d", stamp)
        folder.mkdir(parents=True, exist_ok=True)
        base = time.strftime("%H_%M_%S", stamp)
        path, k = folder / f"{base}.ulg", 0
        while path.exists():
            k += 1
            path = folder / f"{base}_{k}.ulg"
        self._file = open(path, "xb")  # noqa: SIM115 -- closed at disarm or close()
        self.path, self._full = path, False
        self.files_written += 1
        w = self._w = UlogWriter(self._file)
        t_us = round(t * 1e6)
        w.header(t_us)
        w.info("sys_name", self.sys_name)
        w.info("ver_hw", "SITL")
        w.info("ver_sw", "learnfly")
        w.info("sys_toolchain", "python")
        w.info("time_ref_utc", 0)
        for topic in TOPICS:
            w.format(topic)
        params = sim.params
        for name in params.names:
            value = params[name]
            kind = DECLARATIONS[name].kind if name in DECLARATIONS else "REAL32"
            w.parameter(name, int(value) if kind == "INT32" else float(value))
        for topic in TOPICS:
            w.subscribe(topic)
            self._next[topic.name] = t
        w.sync()
        self._flushed = -math.inf

    def _prune(self) -> None:
        """Delete the oldest logs until the directory has room for a full new file."""
        logs = list_logs(self.log_dir)
        total = sum(f.size for f in logs)
        while logs and total + self.max_file_bytes > self.max_dir_bytes:
            old = logs.pop(0)
            old.path.unlink(missing_ok=True)
            total -= old.size


def _sample(name: str, sim, t_us: int) -> tuple:
    """The field values of topic ``name`` now, flattened in field order."""
    cmd = sim.commander
    if name == "vehicle_local_position":
        e = sim.estimate
        return (t_us, t_us, e.position_valid, e.position_valid, e.velocity_valid,
                e.velocity_valid, *map(float, e.position), *map(float, e.velocity),
                float(e.yaw))
    if name == "vehicle_local_position_groundtruth":
        tr = sim.truth
        q = tr.quaternion
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        return (t_us, t_us, True, True, True, True, *map(float, tr.position),
                *map(float, tr.velocity), yaw)
    if name == "vehicle_attitude":
        return (t_us, t_us, *map(float, sim.autopilot.estimator.q))
    if name == "actuator_outputs":
        motors = [_pwm(m, cmd.armed) for m in sim.autopilot.motors[:4]]
        return (t_us, len(motors), *motors, *([0.0] * (16 - len(motors))))
    if name == "vehicle_status":
        return (t_us, 2 if cmd.armed else 1, PX4_NAV_STATE.get(cmd.nav_state, 4))
    raise KeyError(name)

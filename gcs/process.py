"""The GCS node: the ground station over real Zenoh.

:class:`GcsNode` connects to the arena's Zenoh hub (the mocap process, ``gcs mocap``, on
``tcp/127.0.0.1:7447`` by default), receives the vehicle's world truth (its sim clock) and
mocap poses (the measurements Y_j), heartbeats and commands the FCC, receives the FCC's
status and set-points, and logs everything to the run's MCAP. :class:`ZenohLink` gives the
mission runner the same :class:`ArenaLink` view of it that the in-process arena gives.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter, deque

import numpy as np

from gcs.arena import Arena
from gcs.flightlog import FlightLog
from gcs.mocap import MocapPose
from learnfly import commands as cmds
from learnfly import keys
from learnfly import messages as msg
from learnfly.arena_secret import resolve
from learnfly.clock import SimClock
from learnfly.command_auth import CommandSigner
from learnfly.intake import DROPS
from learnfly.pose_guard import PoseGuard, source_of
from learnfly.records import RecordError, SetpointRecord
from learnfly.transport import DEFAULT_ENDPOINT, open_session

log = logging.getLogger("gcs")


class ArenaLostError(RuntimeError):
    """A part of the arena stopped answering (a process died, or its messages stopped):
    the message names it; :attr:`who` is ``fcu_sim``, ``fcc`` or ``mocap``."""

    def __init__(self, who: str, text: str):
        super().__init__(text)
        self.who = who


class GcsNode:
    """One vehicle's arena link: truth and mocap in, commands out, status / set-points in."""

    def __init__(self, arena: Arena, vehicle: str, speed: float = 1.0,
                 connect: list[str] | None = None, flightlog: FlightLog | None = None,
                 body: str | None = None, truth_name: str | None = None, secret=None,
                 allow_remote: bool = False):
        self.arena = arena
        self.allow_remote = allow_remote  # a hub off loopback (needs the secret)
        self.secret = resolve(secret)  # a path, else $LEARNFLY_ARENA_SECRET, else open
        self._signer = CommandSigner(self.secret) if self.secret is not None else None
        self.vehicle = vehicle
        self.truth_name = truth_name or vehicle
        self.body = body or next((b for b, v in arena.bodies.items() if v == vehicle), vehicle)
        self.speed = speed
        self.connect = connect or [DEFAULT_ENDPOINT]
        self.clock = SimClock(speed, confirm=3)  # no single first frame sets it
        self.pose_guard = PoseGuard(self.body, warmup=0.5, strict=False)  # no foreign frames
        self.log = flightlog
        self.frames: deque = deque(maxlen=200_000)
        self.status: dict = {}
        self.status_time = -math.inf
        self.status_wall = math.inf  # wall time of the newest status (inf: none yet)
        self.truth_flags = 0  # the newest truth's flags (bit 0: on the ground)
        self.truth_position = np.full(3, np.nan)  # the newest truth's position (NED m)
        self.setpoint_times: deque = deque(maxlen=100_000)  # sim t of the FCC's set-points
        # (t, pacing slips, fusion latency p99 [s] or None) of fcu-sim's telemetry
        self.pacing: deque = deque(maxlen=100_000)
        self.modes: deque = deque(maxlen=100_000)  # (t, fcu_mode, in_air) of each status
        self.truth_count = 0
        self.telemetry_count = 0
        self.heartbeat = True
        self.received: Counter[str] = Counter()  # samples per stream, decoded or dropped
        self.on_receive = None  # on_receive(stream) after each counted sample (lockstep)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._session = None
        self._pub_cmd = None

    # ---- lifecycle ------------------------------------------------------------------
    def start(self) -> GcsNode:
        self._session = open_session(connect=self.connect, secret=self.secret, role="gcs",
                                     allow_remote=self.allow_remote)
        s = self._session
        self._subs = [
            s.declare_subscriber(keys.truth_key(self.truth_name), self._on_truth),
            s.declare_subscriber(keys.mocap_key(self.body), self._on_mocap),
            s.declare_subscriber(keys.status_key(self.vehicle), self._on_status),
            s.declare_subscriber(keys.setpoint_key(self.vehicle), self._on_setpoint),
            s.declare_subscriber(keys.telemetry_key(self.vehicle), self._on_telemetry),
        ]
        self._pub_cmd = s.declare_publisher(keys.command_key(self.vehicle))
        self._hb = threading.Thread(target=self._heartbeat_loop, name="gcs-heartbeat",
                                    daemon=True)
        self._hb.start()
        log.info("zenoh: connecting to %s; truth %s, mocap %s", self.connect,
                 keys.truth_key(self.truth_name), keys.mocap_key(self.body))
        return self

    def close(self) -> None:
        self._stop.set()
        if self._session is not None:
            for sub in self._subs:
                sub.undeclare()
            self._session.close()
            self._session = None

    def wait_for_vehicle(self, timeout: float) -> bool:
        """Wall seconds to wait until truth and FCC status both arrive."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.clock.started and self.status:
                return True
            time.sleep(0.05)
        return False

    # ---- callbacks ------------------------------------------------------------------
    def _on_truth(self, sample) -> None:
        try:
            self._truth(sample)
        finally:
            self._count("truth")

    def _truth(self, sample) -> None:
        m = msg.receive(sample, msg.decode_truth, "truth", log, now=self.clock.window_refs)
        if m is None:
            return
        t = m["t"]
        self.clock.observe(t)
        self.truth_flags = int(m["flags"])
        self.truth_position = np.array(m["position"], dtype=float)
        self.truth_count += 1
        if self.log is not None:
            with self._lock:
                self.log.log_truth(self.vehicle, t, m["position"], m["quaternion"],
                                   m["velocity"], m["rates"], flags=m["flags"])

    def _on_mocap(self, sample) -> None:
        try:
            self._mocap(sample)
        finally:
            self._count("mocap")

    def _mocap(self, sample) -> None:
        m = msg.receive(sample, msg.decode_mocap, "mocap", log, now=self.clock.window_refs)
        if m is None:
            return
        f = MocapPose(self.body, m["capture_time"], np.array(m["position"]),
                      np.array(m["quaternion"]), bool(m["valid"]))
        with self._lock:
            use, why = self.pose_guard.check(f.capture_time, f.position, f.tracking_valid,
                                             *source_of(sample), now=self.clock.now())
            if not use:  # issue 15: a spoofed or unconfirmed frame is no measurement
                if why is not None:
                    DROPS.drop(keys.mocap_key(self.body), "spoof",
                               f"{why}: {self.pose_guard.last_reason}", log)
                return
            self.frames.append(f)
            if self.log is not None:
                t_now = self.clock.now()
                self.log.log_mocap(f.body, f.capture_time, f.position, f.quaternion,
                                   f.tracking_valid,
                                   t_publish=t_now if math.isfinite(t_now) else None)

    def _on_status(self, sample) -> None:
        try:
            self._status(sample)
        finally:
            self._count("status")

    def _status(self, sample) -> None:
        m = msg.receive(sample, msg.decode_json, "status", log, now=self.clock.window_refs)
        if m is None:
            return
        with self._lock:
            self.status = m
            self.status_time = m.get("t", -math.inf)
            self.status_wall = time.monotonic()
            if isinstance(m.get("t"), int | float):
                self.modes.append((float(m["t"]), str(m.get("fcu_mode")),
                                   bool(m.get("in_air"))))
            if self.log is not None and m.get("t") is not None:
                self.log.log_status(self.vehicle, m["t"], m)

    def _on_setpoint(self, sample) -> None:
        try:
            self._setpoint(sample)
        finally:
            self._count("setpoint")

    def _setpoint(self, sample) -> None:
        m = msg.receive(sample, msg.decode_json, "set-point", log, now=self.clock.window_refs)
        if m is None:
            return
        try:
            rec = SetpointRecord.from_dict(m)
        except RecordError as exc:
            log.warning("bad set-point message: %s", exc)
            return
        with self._lock:
            self.setpoint_times.append(rec.t)
            if self.log is not None:
                self.log.log_setpoint(self.vehicle, rec)

    def _on_telemetry(self, sample) -> None:
        try:
            self._telemetry(sample)
        finally:
            self._count("telemetry")

    def _telemetry(self, sample) -> None:
        """fcu-sim's telemetry digest (50 Hz JSON); absent publishers are fine."""
        m = msg.receive(sample, msg.decode_json, "telemetry", log, now=self.clock.window_refs)
        if m is None or not isinstance(m.get("t"), int | float):
            return
        self.telemetry_count += 1
        slips, p99 = m.get("pacing_slips"), m.get("fusion_latency_p99")
        if isinstance(slips, int) and (p99 is None or isinstance(p99, int | float)):
            with self._lock:
                self.pacing.append((float(m["t"]), slips, p99))
        if self.log is not None:
            data = {k: v for k, v in m.items() if k not in ("t", "v")}
            with self._lock:
                self.log.log_telemetry(self.vehicle, float(m["t"]), data)

    def _count(self, kind: str) -> None:
        self.received[kind] += 1
        if self.on_receive is not None:
            self.on_receive(kind)

    def _heartbeat_loop(self) -> None:
        while not self._stop.is_set():
            if self.heartbeat and self.clock.started:
                self.command(cmds.Heartbeat())
            time.sleep(0.1 / max(self.speed, 1e-3))

    # ---- API ------------------------------------------------------------------------
    def command(self, cmd: cmds.Command) -> None:
        t = self.clock.now()
        payload = cmds.encode(t if math.isfinite(t) else 0.0, cmd)
        if self._signer is not None:  # the FCC takes only commands with the arena's MAC
            self._signer.put(self._pub_cmd, keys.command_key(self.vehicle), payload)
        else:
            self._pub_cmd.put(payload)
        if self.log is not None and cmd.kind != "heartbeat" and math.isfinite(t):
            with self._lock:
                self.log.event(t, f"command {cmd.kind}", name="gcs")


class ZenohLink:
    """:class:`gcs.runner.ArenaLink` over a :class:`GcsNode`.

    :meth:`advance` supervises the arena while it waits: ``watch()`` (the launcher's check
    of its children) is called every 0.1 s of wall time, and it raises
    :class:`ArenaLostError` when the sim time has not moved for ``truth_silent`` wall seconds
    (fcu-sim is gone) or the FCC's status is ``status_silent`` sim seconds old and none came
    for ``status_silent_wall`` wall seconds (the FCC is gone, not merely starved by a busy
    host: that is trial health's business), so that no wait lasts forever."""

    def __init__(self, node: GcsNode, watch=None, truth_silent: float = 5.0,
                 status_silent: float = 2.0, status_silent_wall: float = 3.0):
        self.node = node
        self.watch = watch
        self.truth_silent = truth_silent
        self.status_silent = status_silent
        self.status_silent_wall = status_silent_wall

    def check(self) -> None:
        """Raise :class:`ArenaLostError` (or the watcher's error) if the arena is lost."""
        if self.watch is not None:
            self.watch()
        silent = self.node.clock.silent_for()
        if silent > self.truth_silent:
            raise ArenaLostError("fcu_sim", f"no world truth for {silent:.1f} s of wall time "
                                 f"(sim time stopped at {self.now():.2f} s): is fcu-sim "
                                 "running?")
        age = self.now() - self.node.status_time
        wall = time.monotonic() - getattr(self.node, "status_wall", -math.inf)
        if self.node.status and age > self.status_silent and wall > self.status_silent_wall:
            raise ArenaLostError("fcc", f"no FCC status for {age:.1f} s of sim time (at "
                                 f"{self.now():.2f} s): is the fcc running?")

    def now(self) -> float:
        return self.node.clock.now()

    def command(self, cmd: cmds.Command) -> None:
        self.node.command(cmd)

    def advance(self, seconds: float) -> None:
        if seconds <= 0:
            return
        end = self.now() + seconds
        next_check = 0.0
        while self.now() < end:
            if time.monotonic() >= next_check:
                next_check = time.monotonic() + 0.1
                self.check()
            time.sleep(min(0.01, max((end - self.now()) / self.node.speed, 0.0005)))

    def frames_since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        from gcs.links import frames_since

        with self.node._lock:
            return frames_since(self.node.frames, t0)

    def health_data(self, t0: float, t1: float):
        """(set-point times, mocap capture times, (t, mode, in_air) status samples, (t,
        pacing slips, fusion latency p99) telemetry samples) in [t0, t1], as the GCS received
        them."""
        with self.node._lock:
            sp = [t for t in self.node.setpoint_times if t0 <= t <= t1]
            mc = [f.capture_time for f in self.node.frames if t0 <= f.capture_time <= t1]
            modes = [m for m in self.node.modes if t0 <= m[0] <= t1]
            pacing = [p for p in self.node.pacing if t0 <= p[0] <= t1]
        return sp, mc, modes, pacing

    def _status(self, key: str, default=None):
        return self.node.status.get(key, default)

    def flying(self) -> bool:
        return bool(self._status("in_air", False))

    def mode(self) -> str:
        """The FCU's :class:`learnfly.px4.NavState` name as the FCC reports it."""
        return str(self._status("fcu_mode", "UNKNOWN"))

    def controller(self) -> str:
        return str(self._status("controller", "px4"))

    def landed(self) -> bool:
        return not self.flying()

    def armed(self) -> bool:
        return bool(self._status("armed", False))

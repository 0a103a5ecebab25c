"""The run log: one MCAP file per run, written through foxglove-sdk.

Time base
---------
``log_time`` of every message is **sim time in nanoseconds** (docs/architecture.md, principle 2: the
fcu_sim owns the only clock). The methods take sim time in seconds, as the Zenoh payloads
carry it, and round it to the nanosecond. The wall-clock time at which the run started is
stored once, in the ``run`` metadata record (``start_wall_time_unix``), for humans only.

Flush policy
------------
Chunks are at most ``chunk_size`` (32 KiB) uncompressed; the current chunk is finished and
written to the file (``MCAPWriter.flush``) on :meth:`FlightLog.mark_iteration`, on
:meth:`FlightLog.flush`, and whenever the sim time of a logged message is
``flush_period`` (0.2 s) past the last flush. A ``kill -9`` therefore loses at most
``flush_period`` of sim time plus one message interval; a truncated file is read back by
:func:`gcs.flightlog.read_log`. With the 1 MiB default chunks a ``kill -9`` loses the whole
file (docs/flightlog.md).

Non-finite values
-----------------
A message with a NaN or an infinity is *refused*: it is not written, the method returns
``False``, and a warning goes to ``/events`` (on the 1st, 10th, 100th, ... refusal per
topic). Use ``None`` for "not set" in JSON payloads.
"""

from __future__ import annotations

import atexit
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import foxglove
import foxglove.mcap as fmcap
from foxglove import channels as fch
from foxglove import messages as fm

from gcs.flightlog import schemas as sch
from gcs.flightlog.encode import NonFiniteError, dumps, finite, pose_parts, stamp, truth_messages
from gcs.flightlog.record_topics import RecordTopics
from learnfly.records import SetpointRecord

MAX_CHUNK = 32 * 1024
_SMALL = 2 * 1024  # largest message that shares a chunk; bigger ones get a chunk of their own
_LEVELS = {"debug": fm.LogLevel.Debug, "info": fm.LogLevel.Info,
           "warning": fm.LogLevel.Warning, "error": fm.LogLevel.Error,
           "fatal": fm.LogLevel.Fatal}
_COMPRESSION = {"zstd": fmcap.MCAPCompression.Zstd, "lz4": fmcap.MCAPCompression.Lz4,
                None: None}
_SQRT1_2 = math.sqrt(0.5)


class FlightLog(RecordTopics):
    """Writer of one run's MCAP log.

    Parameters
    ----------
    run_dir : path
        Run directory; created if missing. The file is ``run_dir / name`` and must not exist.
    name : str
        File name, default ``run.mcap``.
    flush_period : float
        Sim seconds between forced flushes (default 0.2 s: a ``kill -9`` loses ≤ 0.25 s).
    chunk_size : int
        Largest uncompressed chunk, bytes (default and maximum 32 KiB). A single message
        larger than 2 KiB (an iteration record with its tables) is written in a chunk of
        its own, which may exceed it.
    compression : {"zstd", "lz4", None}
    run_info : mapping, optional
        Extra ``run`` metadata (vehicle, mission, seed, git revision ...); values are str'd.
    wall_time : float, optional
        Unix time of the run start (default ``time.time()`` at :meth:`open`).

    Use as a context manager, or call :meth:`open` and :meth:`close`; the file is also
    closed at interpreter exit. The caller's SIGTERM handler should call :meth:`close`.
    All ``log_*`` methods take sim time ``t`` in seconds and return ``True`` when the
    message was written, ``False`` when it was refused (non-finite value, closed log).
    They are thread-safe.
    """

    def __init__(self, run_dir: str | Path, *, name: str = "run.mcap",
                 flush_period: float = 0.2, chunk_size: int = MAX_CHUNK,
                 compression: str | None = "zstd", run_info: Mapping[str, Any] | None = None,
                 wall_time: float | None = None) -> None:
        if not (math.isfinite(flush_period) and flush_period > 0):
            raise ValueError(f"FlightLog: flush_period = {flush_period}, must be > 0 (s)")
        if not (2 * _SMALL <= chunk_size <= MAX_CHUNK):
            raise ValueError(f"FlightLog: chunk_size = {chunk_size}, must be in "
                             f"[{2 * _SMALL}, {MAX_CHUNK}] bytes")
        if compression not in _COMPRESSION:
            raise ValueError(f"FlightLog: compression = {compression!r}, must be one of "
                             f"{sorted(k for k in _COMPRESSION if k)} or None")
        self.path = Path(run_dir) / name
        self.flush_period = float(flush_period)
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.run_info = {str(k): str(v) for k, v in (run_info or {}).items()}
        self.wall_time = wall_time
        self.refused: dict[str, int] = {}  # topic -> messages refused (non-finite)
        self.last_t_ns: int | None = None  # newest sim time logged
        self.flushed_t_ns: int | None = None  # sim time of the last flush
        self.n_messages = 0
        self._period_ns = round(self.flush_period * 1e9)
        self._lock = threading.RLock()
        self._writer: fmcap.MCAPWriter | None = None
        self._ctx: foxglove.Context | None = None
        self._ch: dict[str, Any] = {}
        self._tracking: dict[str, bool] = {}
        self._static_done = False
        self._time_listeners: list[Callable[[int], None]] = []
        self._down = -2.0  # m NED: the newest set-point's altitude

    # ---- lifecycle ------------------------------------------------------------------
    def open(self) -> FlightLog:
        """Create the file and write the ``run`` metadata."""
        with self._lock:
            if self._writer is not None:
                return self
            if self.path.exists():
                raise FileExistsError(f"FlightLog: {self.path} exists (one log per run)")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._ctx = foxglove.Context()
            opts = fmcap.MCAPWriteOptions(chunk_size=self.chunk_size - _SMALL,
                                          compression=_COMPRESSION[self.compression],
                                          profile="")
            self._writer = foxglove.open_mcap(self.path, context=self._ctx,
                                              writer_options=opts)
            wall = time.time() if self.wall_time is None else float(self.wall_time)
            self.wall_time = wall
            meta = {"start_wall_time_unix": repr(wall),
                    "start_wall_time_iso": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                         time.gmtime(wall)),
                    "time_base": "log_time = sim time, ns (fcu_sim clock)",
                    "frames": "world NED, body FRD; JSON quaternions [w, x, y, z]",
                    "flush_period_s": repr(self.flush_period),
                    "chunk_size_bytes": str(self.chunk_size),
                    "writer": "gcs.flightlog.FlightLog"}
            meta.update(self.run_info)
            self._writer.write_metadata("run", meta)
            atexit.register(self.close)
        return self

    def close(self) -> None:
        """Write the summary and close the file (idempotent)."""
        with self._lock:
            if self._writer is None:
                return
            end = {"last_log_time_ns": str(self.last_t_ns), "messages": str(self.n_messages)}
            end.update({f"refused:{k}": str(v) for k, v in self.refused.items()})
            self._writer.write_metadata("run_end", end)
            self._writer.close()
            self._writer = None
            self._ch.clear()
            self._ctx = None
            atexit.unregister(self.close)

    def __enter__(self) -> FlightLog:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    @property
    def context(self) -> foxglove.Context | None:
        """The foxglove-sdk context every channel logs to (None while closed): another sink,
        such as the live WebSocket server (:mod:`gcs.flightlog.live`), may attach to it."""
        return self._ctx

    def add_time_listener(self, fn: Callable[[int], None]) -> None:
        """Call ``fn(t_ns)`` (under the log's lock, so keep it short) whenever the newest
        logged sim time advances."""
        with self._lock:
            self._time_listeners.append(fn)

    def flush(self) -> None:
        """Finish the current chunk and write it to the file."""
        with self._lock:
            if self._writer is not None:
                self._writer.flush()
                self.flushed_t_ns = self.last_t_ns

    # ---- channels -------------------------------------------------------------------
    def _channel(self, topic: str, kind: Any, schema: dict | None = None) -> Any:
        ch = self._ch.get(topic)
        if ch is None:
            if schema is not None:
                ch = foxglove.Channel(topic, schema=schema, context=self._ctx)
            else:
                ch = kind(topic, context=self._ctx)
            self._ch[topic] = ch
        return ch

    @staticmethod
    def _t_ns(t: float) -> int:
        t = float(t)
        if not math.isfinite(t) or t < 0:
            raise NonFiniteError(f"sim time t = {t} must be finite and >= 0")
        return round(t * 1e9)

    def _write(self, topic: str, t_ns: int, ch: Any, msg: Any, size: int) -> None:
        big = size > _SMALL
        if big:
            self._writer.flush()
        ch.log(msg, log_time=t_ns)
        self.n_messages += 1
        if self.last_t_ns is None or t_ns > self.last_t_ns:
            self.last_t_ns = t_ns
            for fn in self._time_listeners:
                fn(t_ns)
        if self.flushed_t_ns is None:
            self.flushed_t_ns = t_ns
        if big or t_ns - self.flushed_t_ns >= self._period_ns:
            self.flush()

    def _refuse(self, topic: str, why: str) -> bool:
        n = self.refused.get(topic, 0) + 1
        self.refused[topic] = n
        if math.log10(n).is_integer():  # 1st, 10th, 100th, ...
            t = (self.last_t_ns or 0) / 1e9
            self.event(t, f"refused message #{n} on {topic}: {why}", level="warning",
                       name="flightlog")
        return False

    @staticmethod
    def _pose_msg(t_ns: int, position: Sequence[float], quaternion: Sequence[float],
                  frame_id: str) -> fm.PoseInFrame:
        p, q = pose_parts(position, quaternion)
        return fm.PoseInFrame(timestamp=stamp(t_ns), frame_id=frame_id,
                              pose=fm.Pose(position=p, orientation=q))

    def _log_json(self, topic: str, schema: dict, t_ns: int, payload: dict) -> None:
        s = dumps(payload)
        self._write(topic, t_ns, self._channel(topic, None, schema), s, len(s))

    def _guard(self, topic: str, fn: Any) -> bool:
        with self._lock:
            if self._writer is None:
                self.refused[topic] = self.refused.get(topic, 0) + 1
                return False
            try:
                fn()
            except (NonFiniteError, ValueError, TypeError) as exc:
                return self._refuse(topic, str(exc))
            return True

    # ---- the arena's channels -------------------------------------------------------
    def log_truth(self, veh: str, t: float, position: Sequence[float],
                  quaternion: Sequence[float], velocity: Sequence[float],
                  rates: Sequence[float], flags: int | None = None) -> bool:
        """World truth of a vehicle (the ``world.truth`` payload fields, ~240 Hz).

        Writes ``/world/<veh>/truth`` (PoseInFrame, frame ``ned``), ``/world/<veh>/tf``
        (FrameTransform ``ned`` -> ``<veh>``) and ``/world/<veh>/truth/twist`` (JSON:
        velocity NED m/s, body rates FRD rad/s, quaternion, on_ground/armed from ``flags``).
        """
        topic = sch.truth_topic(veh)

        def go() -> None:
            t_ns = self._t_ns(t)
            pose, tf, s = truth_messages(veh, t, t_ns, position, quaternion, velocity, rates,
                                         flags)
            self._static_tf(t_ns)
            ch_pose, tft, ch_tf, tw, ch_tw = self._truth_channels(veh, topic)
            self._write(topic, t_ns, ch_pose, pose, 100)
            self._write(tft, t_ns, ch_tf, tf, 100)
            self._write(tw, t_ns, ch_tw, s, len(s))

        return self._guard(topic, go)

    def _truth_channels(self, veh: str, topic: str) -> tuple:
        """(pose channel, tf topic, tf channel, twist topic, twist channel) of ``veh``."""
        got = self._ch.get(("truth", veh))
        if got is None:
            tft, tw = sch.tf_topic(veh), sch.truth_twist_topic(veh)
            got = (self._channel(topic, fch.PoseInFrameChannel), tft,
                   self._channel(tft, fch.FrameTransformChannel), tw,
                   self._channel(tw, None, sch.TRUTH_TWIST))
            self._ch[("truth", veh)] = got
        return got

    def _static_tf(self, t_ns: int) -> None:
        """``world`` (ENU, z up, for display) -> ``ned``, once, at the first truth sample."""
        if self._static_done:
            return
        self._static_done = True
        tf = fm.FrameTransform(timestamp=stamp(t_ns), parent_frame_id=sch.FRAME_WORLD_ENU,
                               child_frame_id=sch.FRAME_NED,
                               translation=fm.Vector3(x=0.0, y=0.0, z=0.0),
                               # 180 deg about (1, 1, 0)/sqrt 2: x_ned = y_enu, z_ned = -z_enu
                               rotation=fm.Quaternion(x=_SQRT1_2, y=_SQRT1_2, z=0.0, w=0.0))
        ch = self._channel(sch.TF_STATIC_TOPIC, fch.FrameTransformChannel)
        self._write(sch.TF_STATIC_TOPIC, t_ns, ch, tf, 100)

    def log_mocap(self, body: str, t_capture: float, position: Sequence[float],
                  quaternion: Sequence[float], valid: bool = True,
                  t_publish: float | None = None) -> bool:
        """A mocap frame: ``/mocap/<body>/pose`` (PoseInFrame stamped with the capture time).

        ``log_time`` is ``t_publish`` if given, else the capture time. Frames with
        ``valid = False`` are not written as poses; each change of the tracking state is
        written to ``/mocap/<body>/tracking`` (JSON ``{t, valid}``).
        """
        topic = sch.mocap_topic(body)

        def go() -> None:
            tc_ns = self._t_ns(t_capture)
            lt_ns = tc_ns if t_publish is None else self._t_ns(t_publish)
            ok = bool(valid)
            pose = self._pose_msg(tc_ns, position, quaternion, sch.FRAME_NED) if ok else None
            if self._tracking.get(body) != ok:
                self._tracking[body] = ok
                self._log_json(sch.mocap_tracking_topic(body), sch.MOCAP_TRACKING, lt_ns,
                               {"t": float(t_capture), "valid": ok})
            if pose is not None:
                self._write(topic, lt_ns, self._channel(topic, fch.PoseInFrameChannel),
                            pose, 100)

        return self._guard(topic, go)

    def log_telemetry(self, veh: str, t: float, data: Mapping[str, Any]) -> bool:
        """FCU telemetry ``/fcu/<veh>/telemetry`` (JSON, the fields of the Zenoh
        ``learnfly/fcu/<veh>/telemetry`` payload: :data:`schemas.TELEMETRY`)."""
        topic = sch.telemetry_topic(veh)
        return self._guard(topic, lambda: self._log_json(
            topic, sch.TELEMETRY, self._t_ns(t), {"t": float(t), **data}))

    def log_setpoint(self, veh: str, rec: SetpointRecord) -> bool:
        """A set-point as the FCC sent it: ``/fcc/<veh>/setpoint`` (JSON
        :class:`learnfly.records.SetpointRecord`: trial ``j``, sample ``k``, position)."""
        topic = sch.setpoint_topic(veh)
        if len(rec.position) == 3 and math.isfinite(rec.position[2]):
            self._down = float(rec.position[2])  # the altitude /scene/paths are drawn at
        return self._guard(topic, lambda: self._log_json(
            topic, sch.SETPOINT, self._t_ns(rec.t),
            {**rec.to_dict(), "position": finite("position", rec.position, 3)}))

    def log_status(self, veh: str, t: float, data: Mapping[str, Any]) -> bool:
        """FCC status ``/fcc/<veh>/status`` (JSON, ``FccCore.status()`` with the controller
        internals: :data:`schemas.STATUS`)."""
        topic = sch.status_topic(veh)
        return self._guard(topic, lambda: self._log_json(
            topic, sch.STATUS, self._t_ns(t), {"t": float(t), **data}))

    def event(self, t: float, text: str, level: str = "info", name: str = "gcs") -> bool:
        """A human-readable event on ``/events`` (foxglove.Log)."""
        topic = sch.EVENTS_TOPIC
        if level not in _LEVELS:
            raise ValueError(f"FlightLog.event: level = {level!r}, must be one of "
                             f"{list(_LEVELS)}")

        def go() -> None:
            t_ns = self._t_ns(t)
            msg = fm.Log(timestamp=stamp(t_ns), level=_LEVELS[level], message=str(text),
                         name=name)
            ch = self._channel(topic, fch.LogChannel)
            self._write(topic, t_ns, ch, msg, 64 + len(str(text)) + len(name))

        return self._guard(topic, go)

"""The companion computer's logic as a clock-free core (thesis Appendix A, FCC).

It forwards its own body's mocap poses to the FCU (as VISION_POSITION_ESTIMATE, rate
limited to ``vision_rate_hz``), executes GCS commands (arm, take off, go to, hold, land,
fly a set-point table), streams position set-points in OFFBOARD at ``setpoint_rate_hz``,
and watches the GCS: without a GCS message for ``gcs_timeout`` it holds where it is, after
``gcs_land_timeout`` it lands, and when the GCS comes back it takes commands again.

The shell (``fcc.process``, MAVSDK + Zenoh, or the in-process arena) calls ``on_mocap``,
``on_command``, ``on_fcu`` as messages arrive and ``step(t)`` regularly, and executes the
returned :mod:`fcc.actions` list. Everything it sent is kept for the status and the log.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fcc import actions as act
from fcc.actions import Action
from fcc.adaptive.cascade import VehicleState
from fcc.controllers import NAMES as CONTROLLERS
from fcc.controllers import Controller, VehicleModel
from fcc.setpoint_table import SetpointTable
from learnfly import commands as cmds
from learnfly.commands import ARENA_MARGIN, Command, CommandError
from learnfly.config import Section, load_yaml
from learnfly.intake import DROPS, Drops
from learnfly.pose_guard import PoseGuard, Source
from learnfly.records import SetpointRecord


@dataclass(frozen=True)
class Geofence:
    """The arena's flight volume (NED m, each axis ``(low, high)``), enforced where
    commands enter: a ``goto`` target, a take-off height and every point of a set-point table
    must be ``margin`` inside every face (the floor too), room for the position loop to
    brake and settle (PX4's own fence stays the last line)."""

    north: tuple[float, float]
    east: tuple[float, float]
    down: tuple[float, float]
    margin: float = ARENA_MARGIN  # m

    @staticmethod
    def from_arena_file(path: str, margin: float = ARENA_MARGIN) -> Geofence:
        """The ``flight_volume`` of an arena file (``gcs/arenas/<name>.yaml``), read without
        the GCS (the FCC imports ``learnfly`` only); :class:`ConfigError` if malformed."""
        s = Section(load_yaml(path), str(path))
        vol = s.section("flight_volume")
        axes = []
        for key in ("north", "east", "down"):
            lo, hi = vol.vector(key, 2)
            if not lo < hi:
                raise vol.error(key, f"= [{lo:g}, {hi:g}], must be [low, high] with low < high")
            axes.append((lo, hi))
        return Geofence(*axes, margin=margin)

    def violation(self, points: np.ndarray) -> str | None:
        """Why the first point outside the fence is, or None: ``points`` (N, 3) NED."""
        P = np.atleast_2d(np.asarray(points, float))
        m = self.margin
        for axis, (name, (lo, hi)) in enumerate((("north", self.north), ("east", self.east),
                                                  ("down", self.down))):
            bad = np.flatnonzero((P[:, axis] < lo + m) | (P[:, axis] > hi - m))
            if bad.size:
                k = int(bad[0])
                where = f"point {k} " if len(P) > 1 else ""
                return (f"{where}{np.round(P[k], 3).tolist()} is outside the arena fence: "
                        f"{name} must be in [{lo + m:g}, {hi - m:g}] m (volume [{lo:g}, "
                        f"{hi:g}] m less a {m:g} m braking margin)")
        return None


@dataclass(frozen=True)
class FccConfig:
    vehicle: str
    body: str
    vision_rate_hz: float = 100.0
    setpoint_rate_hz: float = 20.0
    gcs_timeout: float = 1.0  # s without GCS messages -> hold
    gcs_land_timeout: float = 10.0  # s without GCS messages -> land
    controller: str = "px4"  # px4 | mrac | mrac-hedging | l1 (fcc/controllers.py)
    control_rate_hz: float = 100.0  # set-point rate of the adaptive controllers
    model: VehicleModel | None = None  # what the adaptive controllers believe
    fence: Geofence | None = None  # the arena box: goto / table points outside are refused
    # vision rate limit on capture times instead of the shell's clock: a shell that forwards
    # each pose as it arrives (free-running fcc.process) must not hold a frame back for the
    # jitter of its arrival
    vision_by_capture: bool = False


@dataclass
class FcuDigest:
    """What the FCC knows of the FCU from telemetry; ``mode`` is a
    :class:`learnfly.px4.NavState` name (or ``"UNKNOWN"``)."""

    armed: bool = False
    in_air: bool = False
    mode: str = "UNKNOWN"
    position: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    velocity: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))


class FccCore:
    def __init__(self, config: FccConfig, drops: Drops | None = None):
        self.config = config
        self.drops = DROPS if drops is None else drops  # the shell's refused input
        self.fcu = FcuDigest()
        self.state = "idle"  # idle | hold | goto | table | landing | gcs_lost_hold | gcs_lost_land
        self.target = np.full(3, math.nan)
        self.yaw = 0.0
        self.table: SetpointTable | None = None
        self.last_gcs = -math.inf
        self.gcs_lost = False
        self.events: deque[str] = deque(maxlen=256)
        self.sent: deque[SetpointRecord] = deque(maxlen=4096)  # the applied set-points
        self._latest_pose: tuple[float, np.ndarray, np.ndarray] | None = None
        # spoofing detection (issue 15, item 3): 0.2 s of a consistent stream before poses
        # pass again, well inside the FCU's 1 s vision-loss timeout (EKF2_NOAID_TOUT)
        self.pose_guard = PoseGuard(config.body, recover=0.2)
        self._last_vision_sent = -math.inf
        self._last_vision_capture = -math.inf
        self._pose_fresh = False  # _latest_pose not forwarded yet
        self._next_setpoint = -math.inf
        self._pending: list[Action] = []
        self.rejected_commands = 0
        self.controller = self._make_controller(config.controller)
        self._next_control = -math.inf

    # ---- inputs ---------------------------------------------------------------------
    def on_mocap(self, t: float, capture_time: float, position: np.ndarray,
                 quaternion: np.ndarray, valid: bool = True, source: Source = None,
                 sn: int | None = None) -> None:
        """A decoded pose of this body; one that :class:`learnfly.pose_guard.PoseGuard`
        flags (a second publisher, a jump) is not forwarded, nor any until the stream is
        consistent again: the FCU coasts and fails safe as for a dropout."""
        was = self.pose_guard.suspect
        use, why = self.pose_guard.check(capture_time, position, valid, source, sn, now=t)
        if why is not None:  # an absurd capture time forwarded before blocks nothing after
            self._last_vision_capture = -math.inf
            self._pose_fresh = False  # and the last good pose is not sent again
        if why is not None and not was:
            self.events.append(f"{t:.2f} mocap of {self.config.body} suspect ({why}): "
                               f"{self.pose_guard.last_reason}; not forwarding it")
        if was and not self.pose_guard.suspect:
            self.events.append(f"{t:.2f} mocap of {self.config.body} consistent again: "
                               "forwarding it")
        if not use:
            return
        if valid and np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion)):
            self._latest_pose = (capture_time, np.asarray(position, float),
                                 np.asarray(quaternion, float))
            self._pose_fresh = True

    def on_fcu(self, t: float, digest: FcuDigest) -> None:
        self.fcu = digest

    def on_command(self, t: float, cmd: Command) -> None:
        """A GCS command (already validated by :mod:`learnfly.commands`). Raises
        :class:`CommandError` when the FCC refuses it in its present state."""
        self.last_gcs = t
        if self.gcs_lost:
            self.gcs_lost = False
            self.events.append(f"{t:.2f} GCS back: taking commands again")
        try:
            self._execute_command(t, cmd)
        except (CommandError, ValueError) as exc:
            self.rejected_commands += 1
            raise CommandError(f"command {cmd.kind!r} refused: {exc}") from exc

    # ---- commands -------------------------------------------------------------------
    def _execute_command(self, t: float, cmd: Command) -> None:
        match cmd:
            case cmds.Heartbeat():
                pass
            case cmds.Arm():
                self._pending.append(act.Arm())
            case cmds.Disarm():
                self._pending.append(act.Disarm())
            case cmds.Takeoff(altitude=alt):
                f = self.config.fence
                if f is not None and not f.down[0] + f.margin <= -alt:
                    raise CommandError(f"take-off to {alt:g} m is above the arena fence "
                                       f"({-(f.down[0] + f.margin):g} m with the margin)")
                self._pending.append(act.Takeoff(alt))
                self.state = "idle"
            case cmds.Goto(position=position, yaw=yaw):
                self._check_fence(np.array([position], dtype=float))
                self.target = np.array(position, dtype=float)
                self.yaw = yaw
                self._start_streaming("goto")
            case cmds.Hold():
                self.target = self._here()
                self._start_streaming("hold")
            case cmds.Land():
                self.state = "landing"
                self._pending.append(act.Land())
            case cmds.Table():
                self._fly_table(t, cmd)
            case cmds.SelectController(name=name):
                self._select_controller(t, name)
            case _:
                raise CommandError(f"not a command: {cmd!r}")

    def _select_controller(self, t: float, name: str) -> None:
        if name not in CONTROLLERS:
            raise CommandError(f"controller {name!r}: must be one of {', '.join(CONTROLLERS)}")
        if name != self.controller.name:
            self.controller = self._make_controller(name)
            self._next_control = -math.inf
            self.events.append(f"{t:.2f} controller: {name}")

    def _make_controller(self, name: str) -> Controller:
        if name != "px4" and self.config.model is None:
            raise ValueError(f"controller {name!r} needs the vehicle model (FccConfig.model)")
        return Controller(name, self.config.model) if self.config.model else \
            Controller("px4", VehicleModel(1.0, 0.5, {}, 0.0))

    def _check_fence(self, points: np.ndarray) -> None:
        if self.config.fence is not None and (why := self.config.fence.violation(points)):
            raise CommandError(why)

    def _fly_table(self, t: float, cmd: cmds.Table) -> None:
        U = cmd.U if cmd.U.shape[1] == 3 else \
            np.column_stack([cmd.U, np.full(len(cmd.U), cmd.hold_down)])
        self._check_fence(U)
        table = SetpointTable(t_ilc=cmd.t_ilc, U=cmd.U, start=cmd.start,
                              interpolation=cmd.interpolation, hold_down=cmd.hold_down,
                              yaw=cmd.yaw, iteration=cmd.iteration)
        self.table = table
        self.yaw = table.yaw
        self._start_streaming("table")
        self.events.append(f"{t:.2f} table j={table.iteration}: {table.n} samples at "
                           f"{table.t_ilc:g} s from t={table.start:.2f}")

    def _start_streaming(self, state: str) -> None:
        if self.state not in ("hold", "goto", "table", "gcs_lost_hold"):
            self._next_setpoint = -math.inf
            self._pending.append(act.StartOffboard())  # after the first set-points
        self.state = state

    def _here(self) -> np.ndarray:
        if self._latest_pose is not None:
            return self._latest_pose[1].copy()
        return self.fcu.position.copy()

    # ---- the tick -------------------------------------------------------------------
    def step(self, t: float) -> list[Action]:
        actions: list[Action] = []
        self._watch_gcs(t, actions)
        actions.extend(self.vision(t))
        # set-point streaming
        streaming = self.state in ("hold", "goto", "table", "gcs_lost_hold")
        if streaming and self.controller.high_rate:
            if t >= self._next_control:
                self._next_control = max(self._next_control + 1 / self.config.control_rate_hz, t)
                self._control(t, actions)
        elif streaming and t >= self._next_setpoint:
            period = 1.0 / self.config.setpoint_rate_hz
            late = t - self._next_setpoint > period  # a new stream, or the shell stalled
            self._next_setpoint = t + period if late else self._next_setpoint + period
            if self.state == "table" and self.table is not None and t < self.table.end:
                # on a table, send each sample when it starts: the stream sits on the table
                # grid, so the applied U_j does not depend on the phase of the stream
                tb = self.table
                k_next = max(0, math.floor((t - tb.start) / tb.t_ilc + 1e-9) + 1)
                self._next_setpoint = min(self._next_setpoint, tb.start + k_next * tb.t_ilc)
            sp, j, k = self._setpoint(t)
            actions.append(act.PositionSetpoint(sp, yaw=self.yaw))
            self.sent.append(SetpointRecord(t, j, k, tuple(float(v) for v in sp)))
        actions.extend(self._pending)  # offboard after the first set-point of a stream
        self._pending.clear()
        return actions

    def vision(self, t: float) -> list[Action]:
        """The vision pose to forward now, if any (``step`` calls it; an event-driven shell
        also calls it after each ``on_mocap``): each new frame once, at most
        ``vision_rate_hz`` (of ``t``, or of capture time with ``vision_by_capture``). A stale
        pose is never repeated: without frames the FCU must notice the loss and coast."""
        if self._latest_pose is None or not self._pose_fresh or \
                self._latest_pose[0] <= self._last_vision_capture:
            return []
        tc, p, q = self._latest_pose
        since = tc - self._last_vision_capture if self.config.vision_by_capture else \
            t - self._last_vision_sent
        if since < 1.0 / self.config.vision_rate_hz - 1e-9:
            return []
        self._last_vision_sent = t
        self._last_vision_capture = tc
        self._pose_fresh = False
        return [act.VisionPose(tc, p, q)]

    def _control(self, t: float, actions: list[Action]) -> None:
        """An adaptive controller's command for the current position set-point."""
        sp, j, k = self._setpoint(t)
        action, ok, reason = self.controller.command(t, self._vehicle_state(), sp, self.yaw)
        if not ok:
            self.events.append(f"{t:.2f} {self.controller.name} fell back to px4 hold: {reason}")
            self.controller = self._make_controller("px4")
            self.target = self._here()
            if self.state == "table":
                self.state = "hold"
            self._next_setpoint = -math.inf
            return
        actions.append(action)
        self.sent.append(SetpointRecord(t, j, k, tuple(float(v) for v in sp)))

    def _vehicle_state(self) -> VehicleState | None:
        if self._latest_pose is None:
            return None
        tc, p, q = self._latest_pose
        v = self.fcu.velocity
        return VehicleState(tc, p.copy(), v.copy(), q.copy(),
                            bool(np.all(np.isfinite(v)) and np.all(np.isfinite(p))))

    def _setpoint(self, t: float) -> tuple[np.ndarray, int, int]:
        if self.state == "table" and self.table is not None:
            if t < self.table.start:
                # until the table starts, keep the hover set-point: the lifted model assumes
                # the input before sample 0 is the one the vehicle settled on (Remark 54)
                return self.target.copy(), self.table.iteration, -1
            return self.table.value(t), self.table.iteration, self.table.index(t)
        return self.target.copy(), -1, -1

    def _watch_gcs(self, t: float, actions: list[Action]) -> None:
        silent = t - self.last_gcs
        if self.last_gcs == -math.inf:
            return  # no GCS seen yet: nothing to lose
        if silent > self.config.gcs_timeout and not self.gcs_lost:
            self.gcs_lost = True
            if self.fcu.in_air:
                self.target = self._here()
                self.state = "gcs_lost_hold"
                self._next_setpoint = -math.inf
                self.events.append(f"{t:.2f} GCS lost: holding")
        if self.gcs_lost and self.state == "gcs_lost_hold" and \
                silent > self.config.gcs_land_timeout:
            self.state = "gcs_lost_land"
            actions.append(act.Land())
            self.events.append(f"{t:.2f} GCS lost for {silent:.1f} s: landing")

    def status(self) -> dict[str, Any]:
        last = self.sent[-1] if self.sent else None
        return {
            "vehicle": self.config.vehicle, "state": self.state, "gcs_lost": self.gcs_lost,
            "fcu_mode": self.fcu.mode, "armed": self.fcu.armed, "in_air": self.fcu.in_air,
            "fcu_position": [float(v) for v in self.fcu.position],
            "table_iteration": self.table.iteration if self.table else None,
            "last_setpoint": None if last is None else list(last.position),
            "rejected_commands": self.rejected_commands,
            "dropped": self.drops.snapshot(),
            "pose_guard": self.pose_guard.status(),
            **self.controller.status(),
        }

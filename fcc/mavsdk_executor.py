"""The FCC's MAVSDK side: typed actions out, telemetry and the FCU's clock in.

:class:`MavsdkExecutor` carries out :mod:`fcc.actions` through MAVSDK's plugins with the
arguments :mod:`fcc.mavlink_encoding` computes (so the in-process arena, which feeds the
same encoding to fcu-sim's validation, sees the very messages MAVSDK sends):

* :class:`~fcc.actions.VisionPose` -> ``Mocap.set_vision_position_estimate``;
* :class:`~fcc.actions.PositionSetpoint` -> ``Offboard.set_position_ned`` /
  ``set_position_velocity_ned`` / ``set_position_velocity_acceleration_ned``;
* :class:`~fcc.actions.AttitudeSetpoint` -> ``Offboard.set_attitude``;
* arm, disarm, take-off, land -> ``Action`` (these block on their COMMAND_ACK: a worker
  thread runs them); :class:`~fcc.actions.StartOffboard` -> ``Offboard.start``, retried at
  most every 0.2 s of wall time until the FCU reports OFFBOARD.

:func:`read_fcu` turns the telemetry into a :class:`fcc.core.FcuDigest` with the mode as a
:class:`learnfly.px4.NavState` name; :func:`fcu_time` is the FCU's own sim-time stamp
(ATTITUDE / ATTITUDE_QUATERNION ``time_boot_ms``, which fcu-sim streams at 100 / 50 Hz on
the API link), the clock the FCC keeps when the mocap stream pauses.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable

import numpy as np

from fcc import actions as act
from fcc import mavlink_encoding as enc
from fcc.core import FcuDigest
from learnfly.px4 import nav_state_name

log = logging.getLogger("fcc")
OFFBOARD_RETRY = 0.2  # s of wall time between OFFBOARD requests (no request flood)


def fcu_time(telemetry) -> float | None:
    """The newest FCU time stamp [s of sim time] MAVSDK holds (None before the first):
    ``Telemetry.attitude_euler()`` / ``attitude_quaternion()`` ``timestamp_us``."""
    try:
        us = max(telemetry.attitude_euler().timestamp_us,
                 telemetry.attitude_quaternion().timestamp_us)
    except Exception:  # no telemetry yet, or the link is gone
        return None
    return us * 1e-6 if us > 0 else None


def read_fcu(telemetry) -> FcuDigest | None:
    """What the FCU reports (None before its first telemetry)."""
    try:
        pv = telemetry.position_velocity_ned()
        mode = telemetry.flight_mode()
        armed, in_air = telemetry.armed(), telemetry.in_air()
    except Exception:  # no telemetry yet
        return None
    p, v = pv.position, pv.velocity
    return FcuDigest(armed=bool(armed), in_air=bool(in_air),
                     mode=nav_state_name(getattr(mode, "name", str(mode))),
                     position=np.array([p.north_m, p.east_m, p.down_m]),
                     velocity=np.array([v.north_m_s, v.east_m_s, v.down_m_s]))


class MavsdkExecutor:
    """Executes FCC actions on one MAVSDK system (``execute``); ``tick`` retries OFFBOARD."""

    def __init__(self, system, on_refused: Callable[[str], None] | None = None):
        from mavsdk.plugins.action import Action as MavAction
        from mavsdk.plugins.mocap import Mocap
        from mavsdk.plugins.offboard import Offboard

        self.action, self.offboard, self.mocap = MavAction(system), Offboard(system), \
            Mocap(system)
        self.on_refused = on_refused or (lambda text: None)
        self.jobs: queue.Queue = queue.Queue()
        self.stop = threading.Event()
        self.offboard_wanted = False
        self.offboard_active = False
        self.failed = 0
        self._retry_at = 0.0
        self._worker = threading.Thread(target=self._work, name="mavsdk-actions", daemon=True)
        self._worker.start()

    # ---- the blocking calls, one at a time ----------------------------------------------
    def _work(self) -> None:
        while not self.stop.is_set():
            try:
                name, fn = self.jobs.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                fn()
                log.info("%s: done", name)
            except Exception as exc:  # MAVSDK raises ActionError, OffboardError, ...
                log.warning("%s refused by the FCU: %s", name, exc)
                self.on_refused(f"{name} refused by the FCU: {exc}")
                if name == "offboard":
                    self.offboard_wanted = True  # retried on the next tick

    def _start_offboard(self) -> None:
        self.offboard.start()
        self.offboard_active = True

    def _takeoff(self, altitude: float) -> None:
        self.action.set_takeoff_altitude(altitude)
        self.action.takeoff()

    # ---- per tick -----------------------------------------------------------------------
    def on_fcu(self, digest: FcuDigest) -> None:
        """The FCU's mode: OFFBOARD is no longer active once it reports another."""
        if digest.mode != "OFFBOARD":
            self.offboard_active = False

    def tick(self) -> None:
        """Request OFFBOARD again if it is wanted and not active (rate limited)."""
        if self.offboard_wanted and not self.offboard_active and \
                time.monotonic() >= self._retry_at:
            self.offboard_wanted = False
            self._retry_at = time.monotonic() + OFFBOARD_RETRY
            self.jobs.put(("offboard", self._start_offboard))

    def execute(self, a: act.Action) -> None:
        """Carry out one action (MAVSDK raises on a lost link: counted, logged, not fatal)."""
        try:
            self._execute(a)
        except Exception as exc:
            self.failed += 1
            if self.failed in (1, 10, 100, 1000) or self.failed % 10000 == 0:
                log.warning("%s not sent (%d so far): %s", type(a).__name__, self.failed, exc)

    def _execute(self, a: act.Action) -> None:
        from mavsdk.plugins.mocap import AngleBody, Covariance, PositionBody, VisionPositionEstimate
        from mavsdk.plugins.offboard import (
            AccelerationNed,
            Attitude,
            PositionNedYaw,
            VelocityNedYaw,
        )

        match a:
            case act.VisionPose():
                c = enc.mavsdk_vision(a)
                self.mocap.set_vision_position_estimate(VisionPositionEstimate(
                    c.time_usec, PositionBody(*c.position), AngleBody(*c.angles),
                    Covariance([math.nan]), 0))
            case act.PositionSetpoint():
                c = enc.mavsdk_position(a)
                pos = PositionNedYaw(*c.position, c.yaw_deg)
                vel = VelocityNedYaw(*c.velocity, c.yaw_deg)
                acc = AccelerationNed(*c.acceleration)
                if c.call is enc.OffboardCall.POSITION_NED:
                    self.offboard.set_position_ned(pos)
                elif c.call is enc.OffboardCall.POSITION_VELOCITY_NED:
                    self.offboard.set_position_velocity_ned(pos, vel)
                else:
                    self.offboard.set_position_velocity_acceleration_ned(pos, vel, acc)
            case act.AttitudeSetpoint():
                c = enc.mavsdk_attitude(a)
                self.offboard.set_attitude(Attitude(c.roll_deg, c.pitch_deg, c.yaw_deg,
                                                    c.thrust))
            case act.StartOffboard():
                self.offboard_wanted = True
            case act.Arm():
                self.jobs.put(("arm", self.action.arm))
            case act.Disarm():
                self.jobs.put(("disarm", self.action.disarm))
            case act.Takeoff(altitude=alt):
                self.jobs.put(("takeoff", lambda: self._takeoff(alt)))
            case act.Land():
                self.offboard_active = False
                self.offboard_wanted = False
                self.jobs.put(("land", self.action.land))
            case _:
                raise TypeError(f"not an FCC action: {a!r}")

    def close(self) -> None:
        self.stop.set()

"""What the FCC core asks its shell to do: one frozen dataclass per action.

The core (:mod:`fcc.core`) and the position controllers (:mod:`fcc.controllers`) return
these; two executors carry them out with the same meaning: MAVSDK towards a real or
simulated FCU (:mod:`fcc.mavsdk_executor`) and the in-process arena
(``gcs/inprocess.py``). How a set-point or a pose becomes a MAVLink message is written once,
in :mod:`fcc.mavlink_encoding`.

Vectors are stored as tuples of floats (NED metres, ``[w, x, y, z]`` quaternions); NaN
means "not set" where a field may be absent. The actions are not validated here: the FCU
validates what it receives, and a refused action is counted there, never flown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

NAN3 = (math.nan, math.nan, math.nan)


def _vector(obj: Any, name: str, value: Any, n: int) -> None:
    """Store ``value`` on ``obj.name`` as a tuple of ``n`` floats (or raise naming it)."""
    try:
        vec = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{type(obj).__name__}.{name} = {value!r}: must be {n} numbers") \
            from exc
    if len(vec) != n:
        raise ValueError(f"{type(obj).__name__}.{name} has {len(vec)} components, must be {n}")
    object.__setattr__(obj, name, vec)


@dataclass(frozen=True)
class Arm:
    """Arm the motors (MAV_CMD_COMPONENT_ARM_DISARM)."""


@dataclass(frozen=True)
class Disarm:
    """Disarm the motors."""


@dataclass(frozen=True)
class Takeoff:
    """Take off to ``altitude`` metres above home (MAV_CMD_NAV_TAKEOFF)."""

    altitude: float


@dataclass(frozen=True)
class Land:
    """Land where the vehicle is (MAV_CMD_NAV_LAND)."""


@dataclass(frozen=True)
class StartOffboard:
    """Switch the FCU to OFFBOARD (after the first set-point of a stream; retried by the
    shell until the FCU reports OFFBOARD)."""


@dataclass(frozen=True)
class PositionSetpoint:
    """A local NED position set-point with optional feed-forwards.

    ``position`` [m], ``velocity`` [m/s] and ``acceleration`` [m/s²] NED, ``yaw`` [rad];
    NaN = not set (a whole velocity or acceleration vector of NaN selects a MAVSDK call
    without it, :func:`fcc.mavlink_encoding.offboard_call`).
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float] = NAN3
    acceleration: tuple[float, float, float] = NAN3
    yaw: float = math.nan

    def __post_init__(self) -> None:
        _vector(self, "position", self.position, 3)
        _vector(self, "velocity", self.velocity, 3)
        _vector(self, "acceleration", self.acceleration, 3)
        object.__setattr__(self, "yaw", float(self.yaw))


@dataclass(frozen=True)
class AttitudeSetpoint:
    """An attitude set-point ``q`` (``[w, x, y, z]``, FRD -> NED) with normalised collective
    ``thrust`` in [0, 1] (SET_ATTITUDE_TARGET)."""

    q: tuple[float, float, float, float]
    thrust: float

    def __post_init__(self) -> None:
        _vector(self, "q", self.q, 4)
        object.__setattr__(self, "thrust", float(self.thrust))


@dataclass(frozen=True)
class VisionPose:
    """A mocap pose for the FCU's estimator: ``capture_time`` [s of sim time], NED
    ``position`` [m], ``quaternion`` ``[w, x, y, z]`` (VISION_POSITION_ESTIMATE)."""

    capture_time: float
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float] = field(default=(1.0, 0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "capture_time", float(self.capture_time))
        _vector(self, "position", self.position, 3)
        _vector(self, "quaternion", self.quaternion, 4)


Action = Arm | Disarm | Takeoff | Land | StartOffboard | PositionSetpoint | AttitudeSetpoint \
    | VisionPose
SETPOINTS = (PositionSetpoint, AttitudeSetpoint)  # the actions that stream in OFFBOARD

"""FCC actions -> the MAVSDK calls the FCC makes -> the MAVLink messages MAVSDK sends (pure).

Two steps, both written once here:

1. ``mavsdk_*``: the arguments the FCC hands MAVSDK for an action (our choice: which
   Offboard call, angles in degrees as MAVSDK wants them). :mod:`fcc.mavsdk_executor`
   makes exactly these calls.
2. ``*_fields``: the fields of the MAVLink message MAVSDK (v4.1.0) sends for that call,
   after ``src/mavsdk/plugins/offboard/offboard_impl.cpp`` and ``mocap/mocap_impl.cpp``:

   * ``Offboard.set_position_ned`` -> SET_POSITION_TARGET_LOCAL_NED, frame LOCAL_NED (1),
     type_mask = IGNORE vx vy vz ax ay az yaw_rate (2552); velocity, acceleration, yaw rate 0;
     yaw in rad (the yaw is *not* ignored: a NaN yaw reaches the FCU);
   * ``Offboard.set_position_velocity_ned`` -> frame 1, type_mask = IGNORE ax ay az yaw_rate
     (2496);
   * ``Offboard.set_position_velocity_acceleration_ned`` -> frame 1, type_mask = IGNORE
     yaw_rate (2048);
   * ``Offboard.set_attitude`` -> SET_ATTITUDE_TARGET, type_mask = IGNORE the three body
     rates (7), q computed by MAVSDK from roll / pitch / yaw, body rates 0, thrust_body 0;
   * ``Mocap.set_vision_position_estimate`` -> VISION_POSITION_ESTIMATE with usec = the
     capture time, x y z, roll pitch yaw [rad], covariance[0] = NaN ("unknown"), reset 0.

   Floats travel as float32, as on the wire.

The in-process arena (``gcs/inprocess.py``) feeds these fields to the same validation
functions fcu-sim's MAVLink endpoint calls, so both ways of running the FCC are refused
for the same reasons.

A quaternion off the unit sphere by more than :data:`UNIT_TOLERANCE` has no Euler angles:
the FCC hands MAVSDK NaN angles for it (never a silently distorted attitude), which the
FCU refuses as a non-unit quaternion.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from fcc.actions import AttitudeSetpoint, PositionSetpoint, VisionPose
from learnfly.geometry import quat_to_euler

# MAV_FRAME
MAV_FRAME_LOCAL_NED = 1
# POSITION_TARGET_TYPEMASK
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 1 << 3, 1 << 4, 1 << 5
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 1 << 6, 1 << 7, 1 << 8
IGNORE_YAW_RATE = 1 << 11
# ATTITUDE_TARGET_TYPEMASK
IGNORE_BODY_ROLL_RATE, IGNORE_BODY_PITCH_RATE, IGNORE_BODY_YAW_RATE = 1, 2, 4

UNIT_TOLERANCE = 1e-2  # | |q| - 1 | beyond which a quaternion is not an attitude (PX4's)


class OffboardCall(enum.Enum):
    """The MAVSDK Offboard call for a position set-point (value: the method name)."""

    POSITION_NED = "set_position_ned"
    POSITION_VELOCITY_NED = "set_position_velocity_ned"
    POSITION_VELOCITY_ACCELERATION_NED = "set_position_velocity_acceleration_ned"


TYPE_MASKS = {
    OffboardCall.POSITION_NED: IGNORE_VX | IGNORE_VY | IGNORE_VZ | IGNORE_AX | IGNORE_AY
    | IGNORE_AZ | IGNORE_YAW_RATE,
    OffboardCall.POSITION_VELOCITY_NED: IGNORE_AX | IGNORE_AY | IGNORE_AZ | IGNORE_YAW_RATE,
    OffboardCall.POSITION_VELOCITY_ACCELERATION_NED: IGNORE_YAW_RATE,
}


def f32(x: float) -> float:
    """``x`` as the float32 a MAVLink (and MAVSDK) float field carries."""
    with np.errstate(over="ignore"):
        return float(np.float32(x))


def _f32s(values) -> tuple[float, ...]:
    return tuple(f32(v) for v in values)


# ---- step 1: what the FCC hands MAVSDK -----------------------------------------------
@dataclass(frozen=True)
class OffboardPosition:
    """Arguments of a MAVSDK Offboard position call: ``PositionNedYaw`` (north, east,
    down [m], yaw [deg]), ``VelocityNedYaw`` (same yaw) and ``AccelerationNed``."""

    call: OffboardCall
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    yaw_deg: float


@dataclass(frozen=True)
class OffboardAttitude:
    """Arguments of ``Offboard.set_attitude``: ``Attitude(roll_deg, pitch_deg, yaw_deg,
    thrust_value)``."""

    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    thrust: float


@dataclass(frozen=True)
class MocapVision:
    """Arguments of ``Mocap.set_vision_position_estimate``: ``time_usec``,
    ``PositionBody(x, y, z)`` [m], ``AngleBody(roll, pitch, yaw)`` [rad]."""

    time_usec: int
    position: tuple[float, float, float]
    angles: tuple[float, float, float]


def offboard_call(sp: PositionSetpoint) -> OffboardCall:
    """The Offboard call for ``sp``: without velocity and acceleration (all NaN)
    ``set_position_ned``, without acceleration ``set_position_velocity_ned``, else
    ``set_position_velocity_acceleration_ned`` (a partly NaN vector is sent as it is)."""
    has_v = any(math.isfinite(v) for v in sp.velocity)
    has_a = any(math.isfinite(a) for a in sp.acceleration)
    if has_a:
        return OffboardCall.POSITION_VELOCITY_ACCELERATION_NED
    if has_v:
        return OffboardCall.POSITION_VELOCITY_NED
    return OffboardCall.POSITION_NED


def attitude_euler(q) -> tuple[float, float, float]:
    """ZYX Euler angles [rad] of the unit quaternion ``q``; NaN for a non-finite or non-unit
    one (off by more than :data:`UNIT_TOLERANCE`)."""
    qa = np.asarray(q, dtype=float)
    if qa.shape != (4,) or not np.all(np.isfinite(qa)):
        return math.nan, math.nan, math.nan
    n = float(np.linalg.norm(qa))
    if abs(n - 1.0) > UNIT_TOLERANCE:
        return math.nan, math.nan, math.nan
    return quat_to_euler(qa / n)


def mavsdk_position(sp: PositionSetpoint) -> OffboardPosition:
    """The MAVSDK arguments for a position set-point (yaw in degrees)."""
    return OffboardPosition(offboard_call(sp), sp.position, sp.velocity, sp.acceleration,
                            math.degrees(sp.yaw))


def mavsdk_attitude(sp: AttitudeSetpoint) -> OffboardAttitude:
    """The MAVSDK arguments for an attitude set-point (Euler angles in degrees)."""
    roll, pitch, yaw = attitude_euler(sp.q)
    return OffboardAttitude(math.degrees(roll), math.degrees(pitch), math.degrees(yaw),
                            sp.thrust)


def mavsdk_vision(v: VisionPose) -> MocapVision:
    """The MAVSDK arguments for a mocap pose (usec carries the capture time, sim time)."""
    usec = round(v.capture_time * 1e6) if math.isfinite(v.capture_time) else 0
    return MocapVision(max(usec, 0), v.position, attitude_euler(v.quaternion))


# ---- step 2: what MAVSDK sends for those calls ---------------------------------------
@dataclass(frozen=True)
class SetPositionTargetLocalNed:
    """SET_POSITION_TARGET_LOCAL_NED (#84) fields (time and target ids left out)."""

    coordinate_frame: int
    type_mask: int
    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    afx: float
    afy: float
    afz: float
    yaw: float
    yaw_rate: float


@dataclass(frozen=True)
class SetAttitudeTarget:
    """SET_ATTITUDE_TARGET (#82) fields (time and target ids left out)."""

    type_mask: int
    q: tuple[float, float, float, float]
    body_roll_rate: float
    body_pitch_rate: float
    body_yaw_rate: float
    thrust: float
    thrust_body: tuple[float, float, float]


@dataclass(frozen=True)
class VisionPositionEstimate:
    """VISION_POSITION_ESTIMATE (#102) fields."""

    usec: int
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    covariance: tuple[float, ...]
    reset_counter: int


def position_target_fields(c: OffboardPosition) -> SetPositionTargetLocalNed:
    """What MAVSDK's ``send_position_ned`` / ``send_position_velocity_ned`` /
    ``send_position_velocity_acceleration_ned`` pack for the call ``c``."""
    p = _f32s(c.position)
    v = _f32s(c.velocity) if c.call is not OffboardCall.POSITION_NED else (0.0,) * 3
    a = _f32s(c.acceleration) if c.call is OffboardCall.POSITION_VELOCITY_ACCELERATION_NED \
        else (0.0,) * 3
    yaw = f32(math.radians(f32(c.yaw_deg)))  # to_rad_from_deg(yaw_deg)
    return SetPositionTargetLocalNed(MAV_FRAME_LOCAL_NED, TYPE_MASKS[c.call], *p, *v, *a, yaw,
                                     0.0)


def mavsdk_quaternion(roll_deg: float, pitch_deg: float, yaw_deg: float
                      ) -> tuple[float, float, float, float]:
    """The quaternion MAVSDK's ``send_attitude`` computes from the Euler angles."""
    r, p, y = (f32(math.radians(f32(a))) for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr = math.cos(r / 2), math.sin(r / 2)
    cp, sp = math.cos(p / 2), math.sin(p / 2)
    cy, sy = math.cos(y / 2), math.sin(y / 2)
    return _f32s((cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                  cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy))


def attitude_target_fields(c: OffboardAttitude) -> SetAttitudeTarget:
    """What MAVSDK's ``send_attitude`` packs for ``set_attitude(c)``."""
    return SetAttitudeTarget(IGNORE_BODY_ROLL_RATE | IGNORE_BODY_PITCH_RATE
                             | IGNORE_BODY_YAW_RATE,
                             mavsdk_quaternion(c.roll_deg, c.pitch_deg, c.yaw_deg),
                             0.0, 0.0, 0.0, f32(c.thrust), (0.0, 0.0, 0.0))


def vision_estimate_fields(c: MocapVision) -> VisionPositionEstimate:
    """What MAVSDK's ``send_vision_position_estimate`` packs for ``c`` (usec as given: the
    sim-time capture stamp)."""
    return VisionPositionEstimate(c.time_usec, *_f32s(c.position), *_f32s(c.angles),
                                  (math.nan,) + (0.0,) * 20, 0)


def encode(action: PositionSetpoint | AttitudeSetpoint | VisionPose
           ) -> SetPositionTargetLocalNed | SetAttitudeTarget | VisionPositionEstimate:
    """The MAVLink message the FCC's MAVSDK shell puts on the wire for ``action``."""
    match action:
        case PositionSetpoint():
            return position_target_fields(mavsdk_position(action))
        case AttitudeSetpoint():
            return attitude_target_fields(mavsdk_attitude(action))
        case VisionPose():
            return vision_estimate_fields(mavsdk_vision(action))
    raise TypeError(f"action {action!r}: no MAVLink message (set-points and poses only)")

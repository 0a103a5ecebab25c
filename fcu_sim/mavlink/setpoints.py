"""Offboard and vision messages to fcu_sim set-points and fixes (pure).

PX4 semantics (``docs/fcu_sim.md``, PX4 ``mavlink_receiver.cpp``): each IGNORE bit of
``type_mask`` makes that component NaN ("not set"); a set-point with nothing set on an
axis is invalid, and so is one with an infinite, out-of-range or (not ignored) NaN field,
an unsupported frame or the force bit. Invalid set-points are refused with a reason and
never reach the commander.
"""

from __future__ import annotations

import math

import numpy as np

from fcu_sim.commander import AttitudeSetpoint
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.physics.rotation import quat_to_euler
from fcu_sim.physics.sensors import PositionSample

# POSITION_TARGET_TYPEMASK
X_IGNORE, Y_IGNORE, Z_IGNORE = 1, 2, 4
VX_IGNORE, VY_IGNORE, VZ_IGNORE = 8, 16, 32
AX_IGNORE, AY_IGNORE, AZ_IGNORE = 64, 128, 256
FORCE_SET, YAW_IGNORE, YAW_RATE_IGNORE = 512, 1024, 2048
# ATTITUDE_TARGET_TYPEMASK
ROLL_RATE_IGNORE, PITCH_RATE_IGNORE, YAW_RATE_IGNORE_ATT = 1, 2, 4
THRUST_BODY_SET, THROTTLE_IGNORE, ATTITUDE_IGNORE = 32, 64, 128
# MAV_FRAME
FRAME_LOCAL_NED, FRAME_BODY_NED = 1, 8
# MAV_ESTIMATOR_TYPE accepted for vision fusion (EKF2 takes VISION and VIO, not MOCAP)
ESTIMATOR_VISION, ESTIMATOR_VIO = 2, 3

MAX_POSITION = 1.0e4  # m: anything farther is garbage, not a set-point
MAX_VELOCITY = 100.0  # m/s
MAX_ACCEL = 100.0  # m/s²
MAX_RATE = 50.0  # rad/s


def _pick(values, mask: int, bits: tuple[int, int, int], limit: float,
          what: str) -> tuple[np.ndarray, str]:
    out = np.full(3, math.nan)
    for k in range(3):
        if mask & bits[k]:
            continue
        v = float(values[k])
        if not math.isfinite(v):
            return out, f"{what} field {k} is {v} but not ignored in type_mask"
        if abs(v) > limit:
            return out, f"{what} field {k} = {v:g} is out of range (|.| <= {limit:g})"
        out[k] = v
    return out, ""


def position_target(frame: int, type_mask: int, p, v, a, yaw: float, yaw_rate: float,
                    yaw_now: float) -> tuple[TrajectorySetpoint | None, str]:
    """SET_POSITION_TARGET_LOCAL_NED -> (set-point, "") or (None, reason).

    ``frame`` LOCAL_NED takes everything as given; BODY_NED (velocity / acceleration
    only) rotates the horizontal components by the current yaw ``yaw_now``:
    :math:`v_{ned} = R_z(\\psi) v_{body}`.
    """
    if frame not in (FRAME_LOCAL_NED, FRAME_BODY_NED):
        return None, f"coordinate frame {frame} not supported (use 1 LOCAL_NED or 8 BODY_NED)"
    if type_mask & FORCE_SET:
        return None, "force set-points (type_mask bit 512) are not supported"
    pos, err = _pick(p, type_mask, (X_IGNORE, Y_IGNORE, Z_IGNORE), MAX_POSITION, "position")
    if not err:
        vel, err = _pick(v, type_mask, (VX_IGNORE, VY_IGNORE, VZ_IGNORE), MAX_VELOCITY,
                         "velocity")
    if not err:
        acc, err = _pick(a, type_mask, (AX_IGNORE, AY_IGNORE, AZ_IGNORE), MAX_ACCEL,
                         "acceleration")
    if err:
        return None, err
    if frame == FRAME_BODY_NED:
        if np.any(np.isfinite(pos)):
            return None, ("BODY_NED position set-points are not supported "
                          "(velocity / acceleration only)")
        if not math.isfinite(yaw_now):
            return None, "BODY_NED set-point needs a heading estimate"
        c, s = math.cos(yaw_now), math.sin(yaw_now)
        for vec in (vel, acc):
            x, y = vec[0], vec[1]
            vec[0], vec[1] = c * x - s * y, s * x + c * y  # NaN stays NaN
    yaw_sp = math.nan
    if not type_mask & YAW_IGNORE:
        if not math.isfinite(yaw) or abs(yaw) > 4 * math.pi:
            return None, f"yaw = {yaw} is not a valid angle"
        yaw_sp = math.remainder(float(yaw), 2 * math.pi)
    yawspeed = math.nan
    if not type_mask & YAW_RATE_IGNORE:
        if not math.isfinite(yaw_rate) or abs(yaw_rate) > MAX_RATE:
            return None, f"yaw_rate = {yaw_rate} is not valid"
        yawspeed = float(yaw_rate)
    sp = TrajectorySetpoint(pos, vel, acc, yaw_sp, yawspeed)
    if not sp.is_valid():
        return None, "no position, velocity or acceleration set on some axis"
    return sp, ""


def attitude_target(type_mask: int, q, rates, thrust: float,
                    thrust_body=None) -> tuple[AttitudeSetpoint | None, str]:
    """SET_ATTITUDE_TARGET -> (set-point, "") or (None, reason).

    Quaternion ``[w, x, y, z]`` unless bit 128; body rates only when the roll- and
    pitch-rate bits are both clear (the yaw rate is then a rate too, else a feed-forward
    unless bit 4); thrust normalised 0..1 (bit 64 ignores it: refused, we need one).
    """
    if type_mask & THROTTLE_IGNORE:
        return None, "thrust ignored (type_mask bit 64): an attitude set-point needs a thrust"
    if type_mask & THRUST_BODY_SET:
        if thrust_body is None or len(thrust_body) != 3:
            return None, "thrust_body missing"
        thrust = -float(thrust_body[2])
    thrust = float(thrust)
    if not math.isfinite(thrust) or not 0.0 <= thrust <= 1.0:
        return None, f"thrust = {thrust} must be in [0, 1]"
    use_rates = not (type_mask & ROLL_RATE_IGNORE) and not (type_mask & PITCH_RATE_IGNORE)
    body_rates = np.full(3, math.nan)
    yaw_rate = math.nan
    r = [float(x) for x in rates]
    if not (type_mask & YAW_RATE_IGNORE_ATT):
        if not math.isfinite(r[2]) or abs(r[2]) > MAX_RATE:
            return None, f"body yaw rate = {r[2]} is not valid"
        yaw_rate = r[2]
    if use_rates:
        if not all(math.isfinite(x) and abs(x) <= MAX_RATE for x in r[:2]):
            return None, f"body rates {r[:2]} are not valid"
        body_rates = np.array([r[0], r[1], yaw_rate if math.isfinite(yaw_rate) else 0.0])
    qd = np.full(4, math.nan)
    if not type_mask & ATTITUDE_IGNORE:
        qd = np.array([float(x) for x in q])
        n = float(np.linalg.norm(qd)) if np.all(np.isfinite(qd)) else math.nan
        if not math.isfinite(n) or abs(n - 1.0) > 1e-2:
            return None, f"quaternion {list(qd)} is not a unit quaternion"
        qd = qd / n
    elif not use_rates:
        return None, "neither attitude nor body rates set"
    ff = math.nan if use_rates else yaw_rate
    return AttitudeSetpoint(qd, thrust, body_rates, ff), ""


def vision_fix(t: float, position, q=None, euler=None) -> tuple[PositionSample | None, str]:
    """A vision fix (capture time ``t`` in sim seconds, NED position, attitude as a
    quaternion or roll/pitch/yaw) -> (sample, "") or (None, reason)."""
    p = np.array([float(x) for x in position])
    if not np.all(np.isfinite(p)) or np.any(np.abs(p) > MAX_POSITION):
        return None, f"vision position {list(p)} is not finite or out of range"
    yaw = math.nan
    if q is not None:
        qa = np.array([float(x) for x in q])
        if np.all(np.isfinite(qa)) and abs(float(np.linalg.norm(qa)) - 1.0) < 1e-2:
            yaw = quat_to_euler(qa / np.linalg.norm(qa))[2]
    elif euler is not None and math.isfinite(float(euler[2])):
        yaw = math.remainder(float(euler[2]), 2 * math.pi)
    return PositionSample(t, p, yaw), ""

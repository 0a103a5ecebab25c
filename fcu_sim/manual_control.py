"""Stick input (MAVLink MANUAL_CONTROL) and the POSCTL / ALTCTL flight tasks (pure).

The mapping is PX4 v1.14's: ``mavlink_receiver.cpp`` turns MANUAL_CONTROL x, y, r in
[-1000, 1000] into pitch, roll, yaw sticks in [-1, 1] and z in [0, 1000] into a throttle
stick in [-1, 1] (500 is centre); ``math::expo_deadzone`` shapes each stick with
``MPC_HOLD_DZ`` and the ``MPC_*_EXPO`` curves. POSCTL (``FlightTaskManualPosition``): the
pitch / roll sticks command a horizontal velocity of up to ``MPC_VEL_MANUAL`` in the
heading frame, the throttle stick a climb / sink rate of up to ``MPC_Z_VEL_MAX_UP`` /
``MPC_Z_VEL_MAX_DN``, the yaw stick a yaw rate of up to ``MPC_MAN_Y_MAX``; centred sticks
lock the position (and the altitude) where braking stops. ALTCTL
(``FlightTaskManualAltitude``): the pitch / roll sticks tilt the vehicle up to
``MPC_MAN_TILT_MAX`` (an acceleration ``g tan(tilt)`` here), the altitude as in POSCTL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fcu_sim.control.position import TrajectorySetpoint

G = 9.81


@dataclass(frozen=True)
class Sticks:
    """Sticks in PX4's ``manual_control_setpoint`` convention, received at sim time ``t``."""

    pitch: float  # forward +
    roll: float  # right +
    throttle: float  # up +, 0 centre
    yaw: float  # clockwise +
    t: float

    @staticmethod
    def from_mavlink(x: float, y: float, z: float, r: float, t: float) -> Sticks:
        """MANUAL_CONTROL fields -> sticks (clamped; NaN / INT16_MAX axes are centred)."""
        def axis(v, scale=1000.0):
            return float(np.clip(v / scale, -1, 1)) if math.isfinite(v) and \
                abs(v) <= 1000 else 0.0
        thr = float(np.clip(z / 1000.0 * 2.0 - 1.0, -1, 1)) if math.isfinite(z) and \
            0 <= z <= 1000 else 0.0
        return Sticks(axis(x), axis(y), thr, axis(r), t)


def deadzone(v: float, dz: float) -> float:
    """PX4 ``math::deadzone``: 0 inside ``dz``, rescaled to [-1, 1] outside."""
    if abs(v) <= dz:
        return 0.0
    return float(np.clip((v - math.copysign(dz, v)) / (1.0 - dz), -1, 1))


def expo(v: float, e: float) -> float:
    """PX4 ``math::expo``: (1 - e) v + e v³."""
    v = float(np.clip(v, -1, 1))
    return (1 - e) * v + e * v ** 3


def expo_deadzone(v: float, e: float, dz: float) -> float:
    return expo(deadzone(v, dz), e)


class ManualTask:
    """POSCTL / ALTCTL set-points from sticks; ``reset`` on entering the mode."""

    def __init__(self):
        self.hold_xy: np.ndarray | None = None
        self.hold_z: float | None = None
        self.yaw_sp = 0.0

    def reset(self, yaw: float) -> None:
        self.hold_xy, self.hold_z, self.yaw_sp = None, None, yaw  # lock where it stops

    def setpoint(self, s: Sticks, position: np.ndarray, velocity: np.ndarray, params,
                 dt: float, altitude_only: bool) -> TrajectorySetpoint:
        p = params
        dz = float(p["MPC_HOLD_DZ"])
        sp = TrajectorySetpoint.empty()
        yaw_rate = math.radians(p["MPC_MAN_Y_MAX"]) * expo_deadzone(s.yaw, p["MPC_YAW_EXPO"],
                                                                    dz)
        self.yaw_sp = math.remainder(self.yaw_sp + yaw_rate * dt, 2 * math.pi)
        sp.yaw, sp.yawspeed = self.yaw_sp, yaw_rate
        c, sn = math.cos(self.yaw_sp), math.sin(self.yaw_sp)
        fwd = expo_deadzone(s.pitch, p["MPC_XY_MAN_EXPO"], dz)
        right = expo_deadzone(s.roll, p["MPC_XY_MAN_EXPO"], dz)
        if altitude_only:
            a = G * math.tan(math.radians(p["MPC_MAN_TILT_MAX"]))
            sp.acceleration[:2] = a * np.array([c * fwd - sn * right, sn * fwd + c * right])
            self.hold_xy = None
        elif fwd == 0.0 and right == 0.0:
            if self.hold_xy is None:  # lock where braking stops
                v = velocity[:2]
                self.hold_xy = position[:2] + v * np.linalg.norm(v) / (2 * p["MPC_ACC_HOR"])
            sp.position[:2] = self.hold_xy
        else:
            self.hold_xy = None
            sp.velocity[:2] = p["MPC_VEL_MANUAL"] * np.array([c * fwd - sn * right,
                                                               sn * fwd + c * right])
        up = expo_deadzone(s.throttle, p["MPC_Z_MAN_EXPO"], dz)
        if up == 0.0:
            if self.hold_z is None:
                self.hold_z = float(position[2] + velocity[2] * abs(velocity[2])
                                    / (2 * G * 0.5))
            sp.position[2] = self.hold_z
        else:
            self.hold_z = None
            sp.velocity[2] = -up * (p["MPC_Z_VEL_MAX_UP"] if up > 0 else p["MPC_Z_VEL_MAX_DN"])
        return sp

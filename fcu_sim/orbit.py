"""The ORBIT flight task (MAV_CMD_DO_ORBIT), as PX4 v1.14's ``FlightTaskOrbit`` (pure).

Radius ``r`` > 0 flies clockwise seen from above, < 0 counter-clockwise; |r| is limited to
[``RADIUS_MIN``, ``RADIUS_MAX``] and the tangential speed so that the centripetal
acceleration v²/|r| stays within ``MPC_ACC_HOR`` (PX4 limits it the same way). The vehicle
first flies to the nearest point of the circle with the auto set-point, then moves a
set-point along the circle at the speed (position, tangential velocity and centripetal
acceleration feed-forward). Yaw behaviour (param3, ORBIT_YAW_BEHAVIOUR): 0 front to the
centre (PX4's default), 1 hold the initial heading, 2 uncontrolled (held), 3 front along
the tangent, 4 RC-controlled (held here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fcu_sim.control.position import TrajectorySetpoint

RADIUS_MIN, RADIUS_MAX = 1.0, 1000.0  # m (FlightTaskOrbit _radius_min / _radius_max)
DEFAULT_SPEED = 1.0  # m/s when param2 is NaN (PX4: the current one, 1 m/s at start)
ON_CIRCLE = 0.3  # m: within this of the circle the set-point starts moving along it


@dataclass
class Orbit:
    """An orbit in local NED: ``center`` (N, E), signed ``radius``, ``speed``, ``z``."""

    center: np.ndarray
    radius: float
    speed: float
    z: float
    yaw_behaviour: int = 0
    initial_yaw: float = 0.0
    angle: float = math.nan  # of the moving set-point about the centre, rad
    on_circle: bool = False

    @staticmethod
    def make(center_ne, radius: float, speed: float, z: float, yaw_behaviour: int,
             yaw: float, acc_max: float) -> Orbit:
        """Sanitised as PX4: radius clamped, speed limited by v²/r <= ``acc_max``."""
        sign = 1.0 if radius >= 0 else -1.0
        r = sign * float(np.clip(abs(radius), RADIUS_MIN, RADIUS_MAX))
        v = DEFAULT_SPEED if not math.isfinite(speed) else abs(speed)
        v = min(v, math.sqrt(acc_max * abs(r)))
        return Orbit(np.asarray(center_ne, dtype=float)[:2].copy(), r, v, float(z),
                     int(yaw_behaviour), yaw)

    def approach_point(self, position: np.ndarray) -> np.ndarray:
        """The nearest point of the circle (NED, at the orbit's height)."""
        d = position[:2] - self.center
        n = float(np.linalg.norm(d))
        u = d / n if n > 1e-6 else np.array([1.0, 0.0])
        return np.array([*(self.center + u * abs(self.radius)), self.z])

    def setpoint(self, position: np.ndarray, dt: float) -> TrajectorySetpoint:
        """The on-circle set-point for this tick (call once ``on_circle``)."""
        r = abs(self.radius)
        direction = 1.0 if self.radius > 0 else -1.0  # NED: +angle is clockwise from above
        if math.isnan(self.angle):
            d = position[:2] - self.center
            self.angle = math.atan2(d[1], d[0])
        self.angle = math.remainder(self.angle + direction * self.speed / r * dt, 2 * math.pi)
        radial = np.array([math.cos(self.angle), math.sin(self.angle)])
        tangent = direction * np.array([-radial[1], radial[0]])
        sp = TrajectorySetpoint.empty()
        sp.position = np.array([*(self.center + r * radial), self.z])
        sp.velocity = np.array([*(self.speed * tangent), 0.0])
        sp.acceleration = np.array([*(-self.speed ** 2 / r * radial), 0.0])
        sp.yaw = self.yaw(radial, tangent)
        return sp

    def yaw(self, radial: np.ndarray, tangent: np.ndarray) -> float:
        if self.yaw_behaviour == 0:
            return math.atan2(-radial[1], -radial[0])
        if self.yaw_behaviour == 3:
            return math.atan2(tangent[1], tangent[0])
        return self.initial_yaw

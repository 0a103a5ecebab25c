"""Reference trajectories shared by the GCS (missions, learning) and the FCC (set-point
tables): the eight-shape of thesis eq. (9.13) with smooth start and stop (Fig. 9.7).

.. math::

    x_d = \\tfrac12 \\sin(\\pi s),\\quad y_d = \\cos(\\tfrac{\\pi}{2} s),\\quad z_d = -2

where ``s`` is a warped time: its rate rises smoothly from 0 to 1 over ``ramp`` seconds,
stays at 1 for the laps, and falls back to 0, so position, velocity and acceleration are
continuous and the motion starts and ends in hover at the same point (0, 1, -2)
(Remark 54: every iteration starts from the same hover). One lap takes 4 s at full speed; there
eq. (9.13) peaks at v_max = π/√2 ≈ 2.22 m/s and a_max ≈ 5.24 m/s² (:func:`eight_913` on a
fine grid: ``python -m studies.eight_limits``); ``time_scale`` > 1 slows it down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _smooth_rate_integral(u: np.ndarray) -> np.ndarray:
    """∫_0^u of the quintic smooth step."""
    u = np.clip(u, 0.0, 1.0)
    return u**4 * (10 / 4 - 15 / 5 * u + 6 / 6 * u**2)


def eight_913(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (9.13) at time ``s`` from t_i (full speed): NED position, velocity, acceleration,
    each of shape (len(s), 3).

    .. math:: x_d = \\tfrac12 \\sin(\\pi s),\\quad y_d = \\cos(\\tfrac{\\pi}{2} s),\\quad z_d = -2
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    w1, w2 = math.pi, math.pi / 2
    z = np.zeros_like(s)
    p = np.column_stack([0.5 * np.sin(w1 * s), np.cos(w2 * s), z - 2.0])
    v = np.column_stack([0.5 * w1 * np.cos(w1 * s), -w2 * np.sin(w2 * s), z])
    a = np.column_stack([-0.5 * w1**2 * np.sin(w1 * s), -w2**2 * np.cos(w2 * s), z])
    return p, v, a


@dataclass(frozen=True)
class EightShape:
    """Eight-shape reference in NED (eq. 9.13), ``laps`` loops with smooth start and stop."""

    laps: int = 1
    ramp: float = 2.0  # s of warped time to reach full speed (and to stop)
    time_scale: float = 1.0  # > 1 slows the whole manoeuvre down
    altitude: float = 2.0  # m above the floor (z_d = -altitude)
    center: tuple[float, float] = (0.0, 0.0)  # NED north/east offset of the eight

    @property
    def _s_total(self) -> float:
        return 4.0 * self.laps  # whole laps: the eight ends where it started

    @property
    def _t_full(self) -> float:
        # ramp-up and ramp-down cover ramp/2 of s each
        return self._s_total - self.ramp

    @property
    def duration(self) -> float:
        """Seconds from the start to the stop (``time_scale`` included)."""
        return (2 * self.ramp + self._t_full) * self.time_scale

    def __post_init__(self) -> None:
        if self.laps < 1:
            raise ValueError(f"laps = {self.laps}, must be >= 1")
        if not 0.0 < self.ramp <= 4.0 * self.laps:
            raise ValueError(f"ramp = {self.ramp}, must be in (0, {4 * self.laps}] s")
        if self.time_scale <= 0:
            raise ValueError(f"time_scale = {self.time_scale}, must be > 0")

    def warped_time(self, t: np.ndarray) -> np.ndarray:
        """``s(t)`` (and nothing outside [0, duration]: it holds at the ends)."""
        t = np.asarray(t, dtype=float) / self.time_scale
        r, tf = self.ramp, self._t_full
        s = np.where(
            t < r,
            r * _smooth_rate_integral(t / r),
            np.where(
                t < r + tf,
                r / 2 + (t - r),
                r / 2 + tf + r * (0.5 - _smooth_rate_integral(1.0 - (t - r - tf) / r)),
            ),
        )
        return np.clip(s, 0.0, self._s_total)

    def position(self, t: np.ndarray) -> np.ndarray:
        """Desired NED positions, shape (len(t), 3)."""
        out = eight_913(self.warped_time(np.atleast_1d(t)))[0]
        out[:, 0] += self.center[0]
        out[:, 1] += self.center[1]
        out[:, 2] = -self.altitude
        return out

    @property
    def start(self) -> np.ndarray:
        return self.position(np.array([0.0]))[0]

    def sampled(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(t, positions)`` on a grid of step ``dt`` covering the whole manoeuvre."""
        n = int(round(self.duration / dt)) + 1
        t = np.arange(n) * dt
        return t, self.position(t)

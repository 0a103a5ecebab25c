"""Geofence of the arena: an axis-aligned box in local NED (pure).

The thesis' flight volume is 12 m × 6 m × 4 m (Appendix A): by default the box is centred
on the origin horizontally and spans the 4 m above the floor (z from −4 m to the floor;
below the floor is the ground, never a breach). PX4's ``GF_ACTION`` picks the reaction
(:func:`fcu_sim.failsafe.evaluate`): 2 hold (then land after ``COM_FAIL_ACT_T`` with no
RC, as the offboard-loss failsafe), 3 return, 4 terminate, 5 land, 1 warn only, 0 none.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

CLIP_INSET = 0.05  # m: a clipped target lies this far inside the fence
# s: lag of the hold set-point and the position loop when braking (measured on antx: a
# 7.5 m offboard step at 3.8 m/s stops 0.12 m inside; with 0.1 s it overshoots 0.68 m)
REACTION_S = 0.3


@dataclass(frozen=True)
class Geofence:
    """``lo`` / ``hi`` NED corners in metres; a position outside (by more than
    ``margin``) is a breach."""

    lo: tuple[float, float, float] = (-6.0, -3.0, -4.0)
    hi: tuple[float, float, float] = (6.0, 3.0, math.inf)
    margin: float = 0.0

    def __post_init__(self):
        for k in range(3):
            if not self.lo[k] < self.hi[k]:
                raise ValueError(f"geofence axis {'xyz'[k]}: lower bound {self.lo[k]} must be "
                                 f"below the upper bound {self.hi[k]}")

    @staticmethod
    def arena(length: float = 12.0, width: float = 6.0, height: float = 4.0) -> Geofence:
        """Box ``length`` (north) × ``width`` (east) centred on the origin, ``height`` up."""
        for name, v in (("length", length), ("width", width), ("height", height)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"arena {name} = {v}, must be a positive number of metres")
        return Geofence((-length / 2, -width / 2, -height), (length / 2, width / 2, math.inf))

    @staticmethod
    def parse(text: str) -> Geofence:
        """``"12x6x4"`` (L × W × H in metres) -> :meth:`arena`."""
        m = re.fullmatch(r"\s*([0-9.]+)\s*[xX]\s*([0-9.]+)\s*[xX]\s*([0-9.]+)\s*", text)
        if not m:
            raise ValueError(f"arena {text!r}: expected LxWxH in metres, e.g. 12x6x4")
        return Geofence.arena(*(float(g) for g in m.groups()))

    def clip(self, position_ned, inset: float = CLIP_INSET) -> np.ndarray:
        """The nearest point ``inset`` metres inside the box (a hold or target inside)."""
        lo = np.asarray(self.lo) + inset
        hi = np.asarray(self.hi) - inset
        return np.clip(np.asarray(position_ned, dtype=float), lo, hi)

    @staticmethod
    def predicted(position_ned, velocity_ned, accel: float,
                  reaction: float = REACTION_S) -> np.ndarray:
        """Where braking at ``accel`` (m/s²) after ``reaction`` s would stop (PX4
        ``GF_PREDICT``): p + v (|v| / (2 a) + t_r), per axis."""
        v = np.nan_to_num(np.asarray(velocity_ned, dtype=float))
        return np.asarray(position_ned, dtype=float) + v * (np.abs(v) / (2.0 * accel)
                                                             + reaction)

    def contains(self, position_ned) -> bool:
        p = np.asarray(position_ned, dtype=float)
        lo = np.asarray(self.lo) - self.margin
        hi = np.asarray(self.hi) + self.margin
        return bool(np.all(p >= lo) and np.all(p <= hi))

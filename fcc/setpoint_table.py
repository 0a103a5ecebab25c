"""Time-indexed set-point tables: the ILC input ``U_j`` sampled at ``t_ILC`` (thesis §9.4).

The FCC plays a table from a given sim time with zero-order hold or linear interpolation
and records exactly what it sent, since the learning needs the applied ``U_j``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SetpointTable:
    """``U[k]`` (NED north/east, or north/east/down) applied from ``start + k·t_ilc``.

    Axes not in the table (down, yaw) are held at ``hold_down`` / ``yaw``. After the last
    sample the table holds its last value.
    """

    t_ilc: float
    U: np.ndarray  # shape (N, 2) or (N, 3)
    start: float = 0.0
    interpolation: str = "zoh"  # "zoh" | "linear"
    hold_down: float = -2.0
    yaw: float = 0.0
    iteration: int = 0
    U_copy: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        U = np.array(self.U, dtype=float)
        if U.ndim != 2 or U.shape[1] not in (2, 3) or U.shape[0] < 1:
            raise ValueError(f"U has shape {U.shape}, expected (N, 2) or (N, 3)")
        if not np.all(np.isfinite(U)):
            raise ValueError("U contains NaN or infinite values")
        if not (self.t_ilc > 0 and math.isfinite(self.t_ilc)):
            raise ValueError(f"t_ilc = {self.t_ilc}, must be > 0")
        if self.interpolation not in ("zoh", "linear"):
            raise ValueError(f"interpolation = {self.interpolation!r}, must be zoh or linear")
        U.setflags(write=False)
        object.__setattr__(self, "U", U)

    @property
    def n(self) -> int:
        return self.U.shape[0]

    @property
    def duration(self) -> float:
        return (self.n - 1) * self.t_ilc

    @property
    def end(self) -> float:
        return self.start + self.duration

    def index(self, t: float) -> int:
        """Index of the sample in force at ``t`` (clamped to the table)."""
        k = math.floor((t - self.start) / self.t_ilc + 1e-9)
        return min(max(k, 0), self.n - 1)

    def value(self, t: float) -> np.ndarray:
        """NED position set-point at sim time ``t``."""
        if self.interpolation == "zoh" or t <= self.start or t >= self.end:
            u = self.U[self.index(t)]
        else:
            x = (t - self.start) / self.t_ilc
            k = min(int(math.floor(x)), self.n - 2)
            w = x - k
            u = (1 - w) * self.U[k] + w * self.U[k + 1]
        out = np.empty(3)
        out[: u.size] = u
        if u.size == 2:
            out[2] = self.hold_down
        return out

"""Discrete filters used by the cascade (PX4 ``LowPassFilter2p``-style biquads)."""

from __future__ import annotations

import math

import numpy as np


class LowPass2p:
    """Second-order Butterworth low-pass on a vector signal (PX4 ``LowPassFilter2p``).

    ``cutoff_hz <= 0`` disables the filter (output = input), as in PX4.
    """

    def __init__(self, sample_hz: float, cutoff_hz: float, size: int = 3):
        self.size = size
        self.set_cutoff(sample_hz, cutoff_hz)

    def set_cutoff(self, sample_hz: float, cutoff_hz: float) -> None:
        self.enabled = 0.0 < cutoff_hz < 0.5 * sample_hz
        self.d1 = np.zeros(self.size)
        self.d2 = np.zeros(self.size)
        self._initialised = False
        if not self.enabled:
            return
        fr = sample_hz / cutoff_hz
        ohm = math.tan(math.pi / fr)
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c

    def reset(self, value: np.ndarray) -> np.ndarray:
        """Start from steady state at ``value``."""
        if self.enabled:
            dval = value / (self.b0 + self.b1 + self.b2)
            self.d1 = dval.copy()
            self.d2 = dval.copy()
        self._initialised = True
        return value

    def apply(self, sample: np.ndarray) -> np.ndarray:
        if not self.enabled:
            return sample
        if not self._initialised:
            return self.reset(sample)
        d0 = sample - self.d1 * self.a1 - self.d2 * self.a2
        out = d0 * self.b0 + self.d1 * self.b1 + self.d2 * self.b2
        self.d2 = self.d1
        self.d1 = d0
        return out


class LowPass1p:
    """First-order low-pass ``y += α (x - y)`` with ``α = dt / (dt + 1/(2π f_c))``."""

    def __init__(self, sample_hz: float, cutoff_hz: float, size: int = 3):
        dt = 1.0 / sample_hz
        self.alpha = dt / (dt + 1.0 / (2.0 * math.pi * cutoff_hz)) if cutoff_hz > 0 else 1.0
        self.y: np.ndarray | None = None
        self.size = size

    def reset(self, value: np.ndarray) -> None:
        self.y = np.array(value, dtype=float)

    def apply(self, sample: np.ndarray) -> np.ndarray:
        if self.y is None:
            self.y = np.array(sample, dtype=float)
        else:
            self.y = self.y + self.alpha * (sample - self.y)
        return self.y

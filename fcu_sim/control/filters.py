"""Discrete filters used by the cascade (PX4 ``LowPassFilter2p``-style biquads)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


class LowPass2p:
    """Second-order Butterworth low-pass on a vector signal (PX4 ``LowPassFilter2p``).

    ``cutoff_hz <= 0`` disables the filter (output = input), as in PX4. The coefficients
    (``coef = [enabled, b0, b1, b2, a1, a2]``) and the state (``state = [d1, d2,
    initialised]``) are flat arrays so that the compiled vehicle step (:mod:`fcu_sim.kernels`)
    runs the same filter (:func:`lp2p_apply`) in place.
    """

    def __init__(self, sample_hz: float, cutoff_hz: float, size: int = 3):
        self.size = size
        self.set_cutoff(sample_hz, cutoff_hz)

    def set_cutoff(self, sample_hz: float, cutoff_hz: float) -> None:
        self.enabled = 0.0 < cutoff_hz < 0.5 * sample_hz
        self.coef = np.zeros(6)
        self.state = np.zeros(2 * self.size + 1)
        if not self.enabled:
            return
        fr = sample_hz / cutoff_hz
        ohm = math.tan(math.pi / fr)
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        b0 = ohm * ohm / c
        a1 = 2.0 * (ohm * ohm - 1.0) / c
        a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
        self.coef[:] = (1.0, b0, 2.0 * b0, b0, a1, a2)

    @property
    def d1(self) -> np.ndarray:
        return self.state[: self.size]

    @property
    def d2(self) -> np.ndarray:
        return self.state[self.size : 2 * self.size]

    def reset(self, value: np.ndarray) -> np.ndarray:
        """Start from steady state at ``value``."""
        lp2p_reset(self.coef, self.state, np.asarray(value, dtype=float))
        return value

    def apply(self, sample: np.ndarray) -> np.ndarray:
        out = np.empty(self.size)
        lp2p_apply(self.coef, self.state, np.asarray(sample, dtype=float), out)
        return out


@njit(cache=True)
def lp2p_reset(coef, state, value):
    n = value.shape[0]
    if coef[0] != 0.0:
        s = coef[1] + coef[2] + coef[3]
        for i in range(n):
            state[i] = value[i] / s
            state[n + i] = value[i] / s
    state[2 * n] = 1.0


@njit(cache=True, inline="always")
def lp2p_apply(coef, state, sample, out):
    """One filter step into ``out``: ``d0 = x − a1 d1 − a2 d2``, ``y = b0 d0 + b1 d1 + b2 d2``
    (the first sample starts the filter at steady state and passes through)."""
    n = sample.shape[0]
    if coef[0] == 0.0 or state[2 * n] == 0.0:
        if coef[0] != 0.0:
            lp2p_reset(coef, state, sample)
        for i in range(n):
            out[i] = sample[i]
        return
    b0, b1, b2, a1, a2 = coef[1], coef[2], coef[3], coef[4], coef[5]
    for i in range(n):
        d1 = state[i]
        d2 = state[n + i]
        d0 = sample[i] - d1 * a1 - d2 * a2
        out[i] = d0 * b0 + d1 * b1 + d2 * b2
        state[n + i] = d1
        state[i] = d0


class LowPass1p:
    """First-order low-pass ``y += α (x - y)`` with ``α = dt / (dt + 1/(2π f_c))``; the first
    sample starts it. The state ``[y, initialised]`` is one flat array (:func:`lp1p_apply`)."""

    def __init__(self, sample_hz: float, cutoff_hz: float, size: int = 3):
        dt = 1.0 / sample_hz
        self.alpha = dt / (dt + 1.0 / (2.0 * math.pi * cutoff_hz)) if cutoff_hz > 0 else 1.0
        self.size = size
        self.state = np.zeros(size + 1)

    @property
    def y(self) -> np.ndarray | None:
        return self.state[: self.size].copy() if self.state[self.size] else None

    def reset(self, value: np.ndarray) -> None:
        self.state[: self.size] = value
        self.state[self.size] = 1.0

    def apply(self, sample: np.ndarray) -> np.ndarray:
        out = np.empty(self.size)
        lp1p_apply(self.alpha, self.state, np.asarray(sample, dtype=float), out)
        return out


@njit(cache=True)
def lp1p_apply(alpha, state, sample, out):
    n = sample.shape[0]
    if state[n] == 0.0:
        state[:n] = sample
        state[n] = 1.0
    else:
        for i in range(n):
            state[i] = state[i] + alpha * (sample[i] - state[i])
    out[:] = state[:n]


@njit(cache=True)
def derivative_lp1p(x, prev, alpha, state, dt):
    """Low-passed finite difference ``(x − prev)/dt`` (``prev = [x_prev, set]``, the first
    call differentiates against ``x`` itself); updates ``prev`` and ``state`` in place and
    returns a copy of the output."""
    derivative_lp1p_update(x, prev, alpha, state, dt)
    return state[: x.shape[0]].copy()


@njit(cache=True, inline="always")
def derivative_lp1p_update(x, prev, alpha, state, dt):
    """:func:`derivative_lp1p` without allocation: the output is ``state[:n]``
    (:func:`lp1p_apply`'s filter, element by element)."""
    n = x.shape[0]
    if prev[n] == 0.0:
        prev[:n] = x
        prev[n] = 1.0
    started = state[n] != 0.0
    for i in range(n):
        d = (x[i] - prev[i]) / dt
        prev[i] = x[i]
        state[i] = state[i] + alpha * (d - state[i]) if started else d
    state[n] = 1.0

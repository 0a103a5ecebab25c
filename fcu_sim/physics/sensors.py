"""Sensor models: IMU (gyro and accelerometer with noise and bias) and a position sensor
(GPS-like or vision-like: rate, noise, latency). Every model takes its own seeded
generator; noise blocks are drawn in batches to keep the 250 Hz path cheap.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImuParams:
    """Noise densities in units/√Hz, bias random walks in units/s/√Hz, initial bias std.

    White noise as PX4 SITL's ADIS16448 model; bias random walks of a current consumer MEMS
    IMU (in-run bias instability ~1e-4 m/s², ~1e-5 rad/s over the minutes of a flight).
    """

    gyro_noise_density: float = 1.8e-4  # rad/s/√Hz
    accel_noise_density: float = 1.86e-3  # m/s²/√Hz
    gyro_bias_walk: float = 1.0e-5  # rad/s²/√Hz
    accel_bias_walk: float = 3.0e-4  # m/s³/√Hz
    gyro_bias_init: float = 2.0e-3  # rad/s, std of the turn-on bias
    accel_bias_init: float = 2.0e-2  # m/s²

    def scaled(self, factor: float) -> ImuParams:
        return ImuParams(*(factor * v for v in self.__dict__.values()))


class _NoiseBlock:
    """Standard normal 3-vectors drawn in blocks of ``n``."""

    def __init__(self, rng: np.random.Generator, n: int = 2048):
        self.rng = rng
        self.n = n
        self.buf = rng.standard_normal((n, 3))
        self.i = 0

    def next(self) -> np.ndarray:
        if self.i >= self.n:
            self.buf = self.rng.standard_normal((self.n, 3))
            self.i = 0
        v = self.buf[self.i]
        self.i += 1
        return v


class Imu:
    """``sample(omega_frd, specific_force_frd) -> (gyro, accel)`` at a fixed rate."""

    def __init__(self, params: ImuParams, rate_hz: float, rng: np.random.Generator):
        self.p = params
        self.dt = 1.0 / rate_hz
        self.gyro_std = params.gyro_noise_density * math.sqrt(rate_hz)
        self.accel_std = params.accel_noise_density * math.sqrt(rate_hz)
        self.gyro_walk = params.gyro_bias_walk * math.sqrt(self.dt)
        self.accel_walk = params.accel_bias_walk * math.sqrt(self.dt)
        self.gyro_bias = rng.standard_normal(3) * params.gyro_bias_init
        self.accel_bias = rng.standard_normal(3) * params.accel_bias_init
        self._n = [_NoiseBlock(rng) for _ in range(4)]

    def sample(
        self, omega: np.ndarray, specific_force: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        n = self._n
        self.gyro_bias = self.gyro_bias + self.gyro_walk * n[2].next()
        self.accel_bias = self.accel_bias + self.accel_walk * n[3].next()
        gyro = omega + self.gyro_bias + self.gyro_std * n[0].next()
        accel = specific_force + self.accel_bias + self.accel_std * n[1].next()
        return gyro, accel


@dataclass(frozen=True)
class PositionSensorParams:
    """A position (and yaw) measurement: ``rate_hz``, white noise std, transport latency."""

    rate_hz: float
    position_std: float
    yaw_std: float
    latency: float = 0.0


@dataclass(frozen=True)
class PositionSample:
    time: float  # capture time (sim seconds)
    position: np.ndarray  # NED m
    yaw: float  # rad


class PositionSensor:
    """Samples the truth at ``rate_hz`` and delivers each sample ``latency`` later."""

    def __init__(self, params: PositionSensorParams, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        self.period = 1.0 / params.rate_hz
        self.next_capture = 0.0
        self._queue: deque[tuple[float, PositionSample]] = deque()

    def poll(self, t: float, position: np.ndarray, yaw: float) -> list[PositionSample]:
        """Capture if due; return the samples whose delivery time has come."""
        if t + 1e-12 >= self.next_capture:
            self.next_capture += self.period
            if self.next_capture <= t:
                self.next_capture = t + self.period
            noise = self.rng.standard_normal(4)
            sample = PositionSample(
                t,
                position + self.p.position_std * noise[:3],
                yaw + self.p.yaw_std * noise[3],
            )
            self._queue.append((t + self.p.latency, sample))
        out = []
        while self._queue and self._queue[0][0] <= t + 1e-12:
            out.append(self._queue.popleft()[1])
        return out

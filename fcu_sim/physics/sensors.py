"""Sensor models: IMU (gyro and accelerometer with noise and bias) and a position sensor
(GPS-like or vision-like: rate, noise, latency). Every model takes its own seeded
generator; noise blocks are drawn in batches to keep the 250 Hz path cheap.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numba import njit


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


NOISE_BLOCK = 2048  # IMU noise 3-vectors drawn per block (one block per noise source)


class Imu:
    """``sample(omega_frd, specific_force_frd) -> (gyro, accel)`` at a fixed rate.

    Four standard-normal streams (gyro white, accel white, gyro bias walk, accel bias walk)
    are drawn in blocks of :data:`NOISE_BLOCK` 3-vectors into :attr:`noise` (4, n, 3); the
    compiled step (:func:`imu_sample`, also run by :mod:`fcu_sim.kernels`) consumes them at
    :attr:`index`, and :meth:`refill` draws the next blocks when they run out, in the order
    the bias walks are used first (gyro walk, accel walk, gyro white, accel white).
    """

    def __init__(self, params: ImuParams, rate_hz: float, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        self.dt = 1.0 / rate_hz
        self.gyro_std = params.gyro_noise_density * math.sqrt(rate_hz)
        self.accel_std = params.accel_noise_density * math.sqrt(rate_hz)
        self.gyro_walk = params.gyro_bias_walk * math.sqrt(self.dt)
        self.accel_walk = params.accel_bias_walk * math.sqrt(self.dt)
        self.gyro_bias = rng.standard_normal(3) * params.gyro_bias_init
        self.accel_bias = rng.standard_normal(3) * params.accel_bias_init
        self.gains = np.array([self.gyro_std, self.accel_std, self.gyro_walk, self.accel_walk])
        self.noise = np.empty((4, NOISE_BLOCK, 3))
        for k in range(4):
            self.noise[k] = rng.standard_normal((NOISE_BLOCK, 3))
        self.index = np.zeros(1, dtype=np.int64)

    def refill(self) -> None:
        """Draw the next noise blocks (called when :attr:`index` reached the block end)."""
        for k in (2, 3, 0, 1):
            self.noise[k] = self.rng.standard_normal((NOISE_BLOCK, 3))
        self.index[0] = 0

    def sample(
        self, omega: np.ndarray, specific_force: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.index[0] >= NOISE_BLOCK:
            self.refill()
        gyro, accel = np.empty(3), np.empty(3)
        imu_sample(self.noise, self.index, self.gains, self.gyro_bias, self.accel_bias,
                   np.asarray(omega, dtype=float), np.asarray(specific_force, dtype=float),
                   gyro, accel)
        return gyro, accel


@njit(cache=True, inline="always")
def imu_sample(noise, index, gains, gyro_bias, accel_bias, omega, specific_force, gyro, accel):
    """One IMU sample into ``gyro``, ``accel``: bias random walks, then white noise
    (the caller refills ``noise`` when ``index`` reached its end)."""
    i = index[0]
    for a in range(3):
        gyro_bias[a] = gyro_bias[a] + gains[2] * noise[2, i, a]
        accel_bias[a] = accel_bias[a] + gains[3] * noise[3, i, a]
        gyro[a] = omega[a] + gyro_bias[a] + gains[0] * noise[0, i, a]
        accel[a] = specific_force[a] + accel_bias[a] + gains[1] * noise[1, i, a]
    index[0] = i + 1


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
    """Samples the truth at ``rate_hz`` and delivers each sample ``latency`` later.

    The noise (3 position + 1 yaw standard normals per capture) is drawn from the sensor's
    own generator in blocks: the same numbers, in the same order, as one draw per capture.
    """

    BLOCK = 256

    def __init__(self, params: PositionSensorParams, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        self.period = 1.0 / params.rate_hz
        self.next_capture = 0.0
        self._queue: deque[tuple[float, PositionSample]] = deque()
        self._noise = np.empty((0, 4))
        self._i = 0

    def poll(self, t: float, position: np.ndarray, yaw: float) -> list[PositionSample]:
        """Capture if due; return the samples whose delivery time has come."""
        if t + 1e-12 >= self.next_capture:
            self.next_capture += self.period
            if self.next_capture <= t:
                self.next_capture = t + self.period
            if self._i >= len(self._noise):
                self._noise = self.rng.standard_normal((self.BLOCK, 4))
                self._i = 0
            noise = self._noise[self._i]
            self._i += 1
            p = self.p
            sample = PositionSample(t, position + p.position_std * noise[:3],
                                    yaw + p.yaw_std * float(noise[3]))
            self._queue.append((t + p.latency, sample))
        queue = self._queue
        if not queue or queue[0][0] > t + 1e-12:
            return []
        out = []
        while queue and queue[0][0] <= t + 1e-12:
            out.append(queue.popleft()[1])
        return out

"""Body-rate PID (PX4 ``lib/rate_control/rate_control.cpp``).

.. math::

    \\tau = K \\odot (P e + I - D \\dot\\omega_{meas} + FF\\,\\omega_{sp}),
    \\quad e = \\omega_{sp} - \\omega

The integral is scaled by ``max(0, 1 - (e / 400°/s)²)``, held in a saturated direction,
frozen while landed, reset when disarmed and clamped to ``MC_*R_INT_LIM``. The gyro is
low-passed at ``IMU_GYRO_CUTOFF`` and the D-term input at ``IMU_DGYRO_CUTOFF``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fcu_sim.control.filters import LowPass2p, lp2p_apply
from learnfly.px4 import ParamStore

_AXES = (("ROLLRATE", "RR"), ("PITCHRATE", "PR"), ("YAWRATE", "YR"))
I_FACTOR_RATE = math.radians(400.0)


class RateControl:
    """Stepped rate controller; ``update`` returns the normalised torque command (-1..1)."""

    def __init__(self, params: ParamStore, sample_hz: float):
        self.params = params
        self.sample_hz = sample_hz
        self._version = -1
        self.integral = np.zeros(3)
        self.prev_rate = np.zeros(4)  # the last filtered rate and a "set" flag (D-term input)
        self.saturation_positive = np.zeros(3, dtype=bool)
        self.saturation_negative = np.zeros(3, dtype=bool)
        self._reload()

    def _reload(self) -> None:
        p = self.params
        self.k = np.array([p[f"MC_{a}_K"] for a, _ in _AXES])
        self.gain_p = self.k * np.array([p[f"MC_{a}_P"] for a, _ in _AXES])
        self.gain_i = self.k * np.array([p[f"MC_{a}_I"] for a, _ in _AXES])
        self.gain_d = self.k * np.array([p[f"MC_{a}_D"] for a, _ in _AXES])
        self.gain_ff = self.k * np.array([p[f"MC_{a}_FF"] for a, _ in _AXES])
        self.int_lim = np.array([p[f"MC_{s}_INT_LIM"] for _, s in _AXES])
        self.gains = np.stack([self.gain_p, self.gain_i, self.gain_d, self.gain_ff,
                               self.int_lim])
        self.gyro_lpf = LowPass2p(self.sample_hz, p["IMU_GYRO_CUTOFF"])
        self.dgyro_lpf = LowPass2p(self.sample_hz, p["IMU_DGYRO_CUTOFF"])
        self._version = self.params.version

    def reset(self) -> None:
        self.integral[:] = 0.0

    def check_params(self) -> None:
        """Reload gains and filters if a parameter changed (filters restart)."""
        if self._version != self.params.version:
            self._reload()

    def filter_gyro(self, gyro: np.ndarray) -> np.ndarray:
        """Low-passed body rates (the 'vehicle_angular_velocity' of PX4)."""
        self.check_params()
        return self.gyro_lpf.apply(gyro)

    def update(self, rate: np.ndarray, rate_sp: np.ndarray, dt: float, landed: bool) -> np.ndarray:
        """``rate`` is the filtered gyro (see :meth:`filter_gyro`), FRD rad/s."""
        torque = np.empty(3)
        rate_update(np.asarray(rate, dtype=float), np.asarray(rate_sp, dtype=float), dt, landed,
                    self.dgyro_lpf.coef, self.dgyro_lpf.state, self.prev_rate, self.gains,
                    self.integral, self.saturation_positive, self.saturation_negative, torque)
        return torque


@njit(cache=True, inline="always")
def rate_update(rate, rate_sp, dt, landed, df_coef, df_state, prev_rate, gains, integral,
                sat_pos, sat_neg, torque):
    """D-term input (filtered rate derivative), then :func:`rate_pid` into ``torque`` (which
    holds the derivative on the way: no allocation)."""
    if prev_rate[3] == 0.0:
        prev_rate[:3] = rate
        prev_rate[3] = 1.0
    for i in range(3):
        torque[i] = (rate[i] - prev_rate[i]) / dt
        prev_rate[i] = rate[i]
    lp2p_apply(df_coef, df_state, torque, torque)  # element by element: in place is safe
    rate_pid(rate, rate_sp, torque, dt, landed, gains[0], gains[1], gains[2], gains[3],
             gains[4], integral, sat_pos, sat_neg, torque)


@njit(cache=True, inline="always")
def rate_pid(rate, rate_sp, angular_accel, dt, landed, gain_p, gain_i, gain_d, gain_ff, int_lim,
             integral, sat_pos, sat_neg, torque):
    """τ = P e + I − D ω̇ + FF ω_sp into ``torque`` (may be ``angular_accel``); updates
    ``integral`` in place (PX4 rules)."""
    for i in range(3):
        e = rate_sp[i] - rate[i]
        torque[i] = (gain_p[i] * e + integral[i] - gain_d[i] * angular_accel[i]
                     + gain_ff[i] * rate_sp[i])
    if not landed:
        for i in range(3):
            e = rate_sp[i] - rate[i]
            if sat_pos[i]:
                e = min(e, 0.0)  # do not wind further into a positive saturation
            if sat_neg[i]:
                e = max(e, 0.0)
            i_factor = max(0.0, 1.0 - (e / I_FACTOR_RATE) ** 2)  # less I for large errors
            candidate = integral[i] + i_factor * gain_i[i] * e * dt
            integral[i] = min(max(candidate, -int_lim[i]), int_lim[i])

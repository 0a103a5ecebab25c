"""The identification flight's excitation (thesis §9.4.3): a multisine set-point table.

Pure: the table only; the runner flies it and :mod:`gcs.learning.sysid` fits the model.
"""

from __future__ import annotations

import numpy as np

SECONDS = 40.0  # length of the excitation
OMEGAS = (0.3, 0.6, 1.0, 1.5, 2.2, 3.1, 4.5, 6.3)  # rad/s, the eight's band
AMPLITUDE = 0.12  # m per line and axis
RAMP = 2.0  # s: the amplitude rises and falls linearly over this at both ends


def multisine_table(start: np.ndarray, t_ilc: float, seed: int, seconds: float = SECONDS,
                    omegas: tuple[float, ...] = OMEGAS,
                    amplitude: float = AMPLITUDE) -> tuple[np.ndarray, np.ndarray]:
    """``(tk, U)``: sample times [s] and the (N, 2) north/east set-points [m] about
    ``start``: on each axis a sum of sines at ``omegas`` with seeded random phases, ramped in
    and out so that the table starts and ends at ``start``."""
    n = int(seconds / t_ilc)
    tk = np.arange(n) * t_ilc
    rng = np.random.default_rng(seed)
    ex = np.zeros((n, 2))
    for a in range(2):
        for w in omegas:
            ex[:, a] += amplitude * np.sin(w * tk + rng.uniform(0, 2 * np.pi))
    ramp = np.clip(tk / RAMP, 0.0, 1.0) * np.clip((tk[-1] - tk) / RAMP, 0.0, 1.0)
    return tk, np.asarray(start)[:2] + ex * ramp[:, None]

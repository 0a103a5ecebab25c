"""The tracking metric of the thesis, written once for every process and study."""

from __future__ import annotations

import numpy as np

__all__ = ["e_pos"]


def e_pos(P_m: np.ndarray, P_d: np.ndarray) -> float:
    """Average in-plane position error along the trajectory, eq. (9.11) [m].

    .. math:: e_{pos} = \\frac{1}{N} \\sum_{k} \\lVert p_m(k) - p_d(k) \\rVert_2

    ``P_m``, ``P_d``: shape (N, 2) (north, east) measured and desired positions [m].
    """
    P_m = np.asarray(P_m, dtype=float)
    P_d = np.asarray(P_d, dtype=float)
    if P_m.shape != P_d.shape or P_m.ndim != 2 or P_m.shape[1] != 2:
        raise ValueError(f"e_pos needs two (N, 2) arrays; got {P_m.shape} and {P_d.shape}")
    return float(np.mean(np.hypot(P_m[:, 0] - P_d[:, 0], P_m[:, 1] - P_d[:, 1])))

"""The linear design model of thesis Ch. 2, eqs. (2.14)-(2.17), for tests and studies.

One horizontal axis: double integrator ``x' = A x + B w`` (eq. 2.14, optionally with an
uncertain ``A``) behind the first-order actuator ``x_c' = -M x_c + u, w = M x_c``
(eq. 2.17, i.e. ``w = M/(s+M) u``), driven by an MRAC axis at a fixed step. Integrated
exactly (zero-order hold on ``u`` over each step), so the only approximation is the
controller's own sampling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from fcc.adaptive.mrac import MracAxis, MracDesign

__all__ = ["LinearRun", "simulate_axis"]


@dataclass(frozen=True)
class LinearRun:
    t: NDArray[np.float64]
    x: NDArray[np.float64]  # (N, 2) plant state
    x_i: NDArray[np.float64]  # ideal reference (eq. 2.18)
    x_r: NDArray[np.float64]  # modified reference (eq. 2.19)
    u: NDArray[np.float64]
    w: NDArray[np.float64]
    W_x_hat: NDArray[np.float64]  # (N, 2)
    c: NDArray[np.float64]


def simulate_axis(design: MracDesign, c_fn, horizon: float, dt: float = 0.004,
                  M: float | None = None, dA: ArrayLike | None = None, s: float = -1.0,
                  x0: ArrayLike | None = None) -> LinearRun:
    """Run an MRAC axis on eq. (2.14) (+ eq. 2.17 if ``M`` is given, else ``w = u``).

    ``dA`` (2,) adds the matched uncertainty ``B dA^T`` to ``A`` (Assumption 1 then gives
    ``W_x = W_ideal + dA``). ``c_fn(t)`` is the command [m].
    """
    ax = MracAxis(design, s)
    B = design.B(s)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    if dA is not None:
        A = A + np.outer(B, np.asarray(dA, dtype=float))
    if M is None:
        F = np.zeros((3, 3))
        F[:2, :2] = A
        F[:2, 2] = B
        E = expm(F * dt)
        Ad, Bd = E[:2, :2], E[:2, 2]
    else:
        # augmented state [p, v, x_c]; w = M x_c
        F = np.zeros((4, 4))
        F[:2, :2] = A
        F[:2, 2] = B * M
        F[2, 2] = -M
        F[2, 3] = 1.0
        E = expm(F * dt)
        Ad, Bd = E[:3, :3], E[:3, 3]
    n = int(round(horizon / dt))
    z = np.zeros(2 if M is None else 3)
    if x0 is not None:
        z[:2] = x0
    out = {k: [] for k in ("t", "x", "x_i", "x_r", "u", "w", "W", "c")}
    u = 0.0
    for k in range(n + 1):
        t = k * dt
        c = float(c_fn(t))
        w = u if M is None else M * z[2]
        out["t"].append(t)
        out["x"].append(z[:2].copy())
        out["x_i"].append(ax.x_i.copy())
        out["x_r"].append(ax.x_r.copy())
        out["w"].append(w)
        out["c"].append(c)
        u = ax.step(dt, z[:2], c, w)
        out["u"].append(u)
        out["W"].append(ax.W_x_hat.copy())
        z = Ad @ z + Bd * u
        if not np.all(np.isfinite(z)) or np.abs(z[0]) > 1e3:
            break
    arr = {k: np.array(v) for k, v in out.items()}
    return LinearRun(arr["t"], arr["x"], arr["x_i"], arr["x_r"], arr["u"], arr["w"],
                     arr["W"], arr["c"])

"""Transient run of the synthetic helicopter + MVA under discrete HC (thesis Section 7.4.3).

The LTI model (helicopter with MVA) is driven by N/rev sinusoids whose amplitudes are
piecewise constant (the rotor disturbance ``D_N`` and the HC harmonics ``U_N(k)``); each time
step is propagated exactly with a matrix exponential of the model augmented with a vector
oscillator. Every ``Delta t`` (rounded to whole N/rev periods) the harmonics of ``y`` over
the last interval are extracted (eqs. 5.8-5.9) and the integral HC law
``U(k+1) = U(k) + K_N Y(k)`` (``K_M = I``, as in the eigenvalue analysis) is applied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from studies.harmonic import acsr
from studies.harmonic.analysis import harmonic_coefficients
from studies.harmonic.core import Array


@dataclass(frozen=True)
class Transient:
    """Result: time, outputs ``y`` (n, 10), per-period harmonics of ``y`` and ``U`` history."""

    t: Array
    y: Array
    t_per: Array  # end time of each N/rev period
    Y_per: Array  # (n_periods, 20) harmonics of y per period
    U: Array  # (n_updates, 8)


def simulate(p: acsr.AcsrParams, K_N: Array | None, dt_update: float, t_end: float = 30.0,
             t_on: float = 5.0, steps_per_period: int = 32) -> Transient:
    """Run with HC gain ``K_N`` (None: no control) switched on at ``t_on`` [s]."""
    A, B_d, B_u, C_y, D_yd, D_yu = acsr.helicopter_with_mva(p)
    w = p.omega_N
    period = 2 * np.pi / w
    h = period / steps_per_period
    n = A.shape[0]
    B = np.hstack([B_d, B_u])
    D = np.hstack([D_yd, D_yu])
    # augmented [x; p; q]: x' = A x + p, p' = -w q, q' = w p  (exact sinusoidal forcing)
    Aug = np.zeros((3 * n, 3 * n))
    Aug[:n, :n], Aug[:n, n:2 * n] = A, np.eye(n)
    Aug[n:2 * n, 2 * n:], Aug[2 * n:, n:2 * n] = -w * np.eye(n), w * np.eye(n)
    E = expm(Aug * h)
    Phi, E_p, E_q = E[:n, :n], E[:n, n:2 * n], E[:n, 2 * n:]

    per_update = max(1, int(round(dt_update / period)))
    n_steps = int(round(t_end / h))
    DN = acsr.disturbance(p)
    dc, ds = DN[:3], DN[3:]
    U = np.zeros(8)
    x = np.zeros(n)
    ts, ys, Us = np.empty(n_steps), np.empty((n_steps, 10)), []
    win = per_update * steps_per_period
    k_on = int(np.ceil(t_on / h))
    for k in range(n_steps):
        t = k * h
        c, s = np.cos(w * t), np.sin(w * t)
        vc = np.concatenate([dc, U[:4]])  # cosine amplitudes of [d; u]
        vs = np.concatenate([ds, U[4:]])
        ts[k] = t
        ys[k] = C_y @ x + D @ (vc * c + vs * s)
        p0 = B @ (vc * c + vs * s)
        q0 = B @ (vc * s - vs * c)
        x = Phi @ x + E_p @ p0 + E_q @ q0
        if K_N is not None and k + 1 >= k_on + win and (k + 1 - k_on) % win == 0:
            Y = harmonic_coefficients(ys[k + 1 - win:k + 1], ts[k + 1 - win:k + 1], w)
            U = U + K_N @ Y  # HC update, K_M = I
            Us.append(U.copy())
    n_per = n_steps // steps_per_period
    Y_per = np.array([harmonic_coefficients(ys[i * steps_per_period:(i + 1) * steps_per_period],
                                            ts[i * steps_per_period:(i + 1) * steps_per_period],
                                            w) for i in range(n_per)])
    t_per = (np.arange(n_per) + 1) * period
    return Transient(ts, ys, t_per, Y_per, np.array(Us).reshape(-1, 8))

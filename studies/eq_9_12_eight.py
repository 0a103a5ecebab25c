"""The first trial of the §9.4 experiment on the identified ANT-X loop alone (thesis
*Learning-based control for aerospace systems: methods and applications*, Ch. 9, §9.4).

    python -m studies.eq_9_12_eight [--dt 1e-3]

A hover-point linear simulation: the closed loop of eq. (9.12),

    G(s) = e^{-0.25 s} (0.08 s + 1.94) / (s² + 1.752 s + 2.01)   (set-point -> position),

on each horizontal axis, about the hover point p_0 = (0, 1) m the trial starts from, driven by
the trial j = 0 of a learning mission: U_0 = the eight of eq. (9.13)
(:class:`learnfly.trajectory.EightShape`, one lap, 2 s ramps) at the input times
k t_ILC, held for t_ILC = 0.05 s (20 Hz set-points, zero-order hold). The output is taken
where a mission takes it, at the output times of the lifted model ((m + k) t_ILC, m = 6),
and compared with the reference there: e_pos of eq. (9.11) (:func:`learnfly.metrics.e_pos`).

Method: G is discretised exactly (zero-order hold, ``control.c2d``) on a fine grid ``--dt``
that divides t_ILC and the delay, the staircase input is constant on every grid step, and
the delay is an exact shift by 0.25 s / dt samples (no Padé approximant), so the result is
exact up to rounding. The lifted model of :mod:`gcs.learning.lifted` (what the learner
uses) gives the same number independently (``e_pos_lifted``).

Prints JSON. ``docs/vehicles.md`` quotes ``e_pos``.
"""

from __future__ import annotations

import argparse
import json
import sys

import control
import numpy as np

from learnfly.metrics import e_pos
from learnfly.trajectory import EightShape

NUM = (0.08, 1.94)  # eq. (9.12), numerator
DEN = (1.0, 1.752, 2.01)  # eq. (9.12), denominator
DELAY = 0.25  # s, eq. (9.12)
T_ILC = 0.05  # s, 20 Hz set-points (§9.4)
MISSION_EIGHT = EightShape()  # one lap, 2 s ramps: the missions' eight
SHIFT = 6  # relative degree in samples: 5 of delay + 1 of hold (gcs.learning.lifted)


def _steps(x: float, dt: float, name: str) -> int:
    n = int(round(x / dt))
    if n < 1 or abs(n * dt - x) > 1e-9:
        raise ValueError(f"{name} = {x} s is not a whole number of dt = {dt} s steps")
    return n


def first_trial(dt: float = 1e-3, shape: EightShape = MISSION_EIGHT) -> dict[str, float]:
    """e_pos (eq. 9.11) of trial j = 0 (U_0 = Y_d) on eq. (9.12), fine-grid simulation.

    Parameters
    ----------
    dt : float
        Simulation step [s]; must divide t_ILC = 0.05 s and the 0.25 s delay.
    shape : EightShape
        The reference (eq. 9.13), by default one lap with 2 s ramps as in the missions.

    Returns
    -------
    dict
        ``e_pos`` [m] and the settings it was computed with.
    """
    if not 0.0 < dt <= T_ILC:
        raise ValueError(f"dt = {dt}: must be in (0, {T_ILC}] s")
    per_sample = _steps(T_ILC, dt, "t_ILC")
    n_delay = _steps(DELAY, dt, "the delay")
    n_table = int(round(shape.duration / T_ILC)) + 1  # N of a mission, gcs.runner
    p0 = shape.start[:2]
    t_in = T_ILC * np.arange(n_table)
    U = shape.position(t_in)[:, :2] - p0  # deviations from the hover point
    t_out = T_ILC * (SHIFT + np.arange(n_table))
    n_grid = int(round(t_out[-1] / dt)) + 1
    k = np.minimum(np.arange(n_grid) // per_sample, n_table - 1)  # zero-order hold, then hold
    u = np.vstack([np.zeros((n_delay, 2)), U[k]])[:n_grid]  # exact dead time
    Gd = control.c2d(control.tf(list(NUM), list(DEN)), dt, "zoh")
    y = np.column_stack([control.forced_response(Gd, U=u[:, a]).outputs for a in (0, 1)])
    Y = y[np.round(t_out / dt).astype(int)] + p0
    Y_d = shape.position(t_out)[:, :2]
    return {"e_pos": e_pos(Y, Y_d), "dt": dt, "t_ilc": T_ILC, "n_samples": n_table,
            "window_s": [round(float(t_out[0]), 9), round(float(t_out[-1]), 9)],
            "delay": "exact shift"}


def lifted_first_trial(shape: EightShape = MISSION_EIGHT) -> float:
    """The same e_pos from the learner's lifted model, Y = F (U_0 - p_0) + p_0 (eq. 8.14)."""
    from gcs.learning import lift_continuous

    n_table = int(round(shape.duration / T_ILC)) + 1
    model = lift_continuous(control.tf(list(NUM), list(DEN)), T_ILC, n_table, delay=DELAY,
                            n_axes=2)
    if model.shift != SHIFT:
        raise ValueError(f"lifted model shift = {model.shift}, expected {SHIFT}")
    p0 = shape.start[:2]
    U = shape.position(model.input_times())[:, :2]
    Y = model.apply(U - p0) + p0
    return e_pos(Y, shape.position(model.output_times())[:, :2])


def main(argv: list[str] | None = None) -> int:
    """Print the JSON result; exit code 0."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dt", type=float, default=1e-3, help="simulation step [s] (divides 0.05)")
    args = p.parse_args(argv)
    out = first_trial(args.dt)
    out["e_pos_lifted"] = lifted_first_trial()
    out["thesis_table_9_4_j0"] = 0.422
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

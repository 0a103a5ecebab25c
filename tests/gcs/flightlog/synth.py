"""A synthetic arena run at the arena's rates, shared by the tests and the kill -9 child.

Truth 240 Hz, mocap 100 Hz (with a 0.3 s occlusion), FCU telemetry 50 Hz, set-points and
FCC status 20 Hz, events, and the iteration records of one trial (its ``stop`` record an
:class:`~learnfly.records.IterationRecord` with the tables and the model). Every payload has
the fields of its producer (``FccCore.status()``, the fcu_sim telemetry). Seeded: the same
seed gives the same calls, so a test can compare what it reads with what it wrote.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from learnfly.records import IterationRecord, SetpointRecord

VEH = "antx"
RATES = {"truth": 240, "mocap": 100, "telemetry": 50, "setpoint": 20, "status": 20}
T_ILC = 0.05
OCCLUSION = (4.0, 4.3)  # s, mocap invalid inside


def _quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _due(k: int, rate: int) -> range:
    """Samples m of a ``rate`` Hz stream with m / rate in [k / 240, (k + 1) / 240)."""
    f = RATES["truth"]
    return range(-(-rate * k // f), -(-rate * (k + 1) // f))


def eight(t: float) -> np.ndarray:
    """A small eight shape, NED, z = -2 (the shape of eq. 9.13, not its constants)."""
    w = 2 * np.pi / 10.0
    return np.array([np.sin(w * t), np.sin(2 * w * t) / 2, -2.0])


def calls(duration: float = 10.0, seed: int = 0) -> Iterator[tuple[str, tuple, dict]]:
    """Yield ``(method, args, kwargs)`` of FlightLog calls in sim-time order."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATES["truth"]
    n = round(duration / dt)
    N = round(duration / T_ILC)
    Y_d = np.array([eight(k * T_ILC)[:2] for k in range(N)])
    U_j = Y_d + rng.normal(0.0, 0.01, Y_d.shape)
    markov = np.tile(0.05 * np.exp(-np.arange(N) / 10.0), (2, 1))
    stop = IterationRecord(duration, 0, "stop", mission="synth", algorithm="s-ilc",
                           t_ilc=T_ILC, shift=1, delay_steps=5, markov=markov,
                           params={"P0": 0.1, "R": 0.01, "Q": 0.001, "W_e": 1.0,
                                   "W_du": 0.01, "W_u": 0.0, "accel_max": None},
                           t_start=0.0, U_j=U_j, Y_j=Y_d + 0.01, Y_d=Y_d, e_pos=0.0123,
                           U_next=U_j - 0.01, update_seconds=None, last=True)
    yield "mark_iteration", (0.0, 0, "start"), {}
    yield "event", (0.0, "takeoff done, starting trial 0"), {"level": "info"}
    for k in range(n + 1):
        t = k * dt
        p = eight(t) + rng.normal(0.0, 0.02, 3)
        v = rng.normal(0.0, 0.5, 3)
        q = _quat(0.1 * np.sin(t))
        yield "log_truth", (VEH, t, p, q, v, rng.normal(0.0, 0.1, 3)), {"flags": 2}
        if k % (RATES["truth"] // 20) == 0:  # the 20 Hz streams (k multiple of 12)
            j = k // (RATES["truth"] // 20)
            u = (*U_j[min(j, N - 1)], -2.0)
            yield "log_setpoint", (VEH, SetpointRecord(t, 0, j, u)), {}
            yield "log_status", (VEH, t, status(j, p, U_j[min(j, N - 1)], rng)), {}
        if _due(k, RATES["telemetry"]):
            yield "log_telemetry", (VEH, t, {"position": p + rng.normal(0, 0.005, 3),
                                             "velocity": v, "quaternion": q, "q_sp": q,
                                             "thrust_sp": 0.5 + 0.01 * rng.normal(),
                                             "rates_sp": rng.normal(0.0, 0.1, 3),
                                             "mode": "OFFBOARD", "armed": True,
                                             "landed": False, "landed_state": "IN_AIR"}), {}
        for m in _due(k, RATES["mocap"]):  # capture at m / 100 s, published 5 ms later
            tc = m / RATES["mocap"]
            valid = not (OCCLUSION[0] <= tc < OCCLUSION[1])
            pm = eight(tc) + rng.normal(0.0, 0.001, 3)
            yield "log_mocap", (VEH, tc, pm, _quat(0.0), valid), {"t_publish": tc + 0.005}
        if k == n // 2:
            yield "event", (t, "wind gust"), {"level": "warning"}
    yield "log_iteration", (stop,), {}


def status(j: int, p: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> dict:
    """An ``FccCore.status()`` of the FCC flying sample ``j`` of table 0 with L1."""
    return {"vehicle": VEH, "state": "table", "gcs_lost": False, "fcu_mode": "OFFBOARD",
            "armed": True, "in_air": True, "fcu_position": [float(x) for x in p],
            "table_iteration": 0, "last_setpoint": [float(u[0]), float(u[1]), -2.0],
            "rejected_commands": 0, "controller": "l1",
            "internals": {"controller": "l1", "sigma_hat": rng.normal(0, 1, 2),
                          "v_hat": None, "fallback": False, "reason": ""}}


def write(log: Any, duration: float = 10.0, seed: int = 0) -> int:
    """Play :func:`calls` into a FlightLog; return how many calls returned True."""
    ok = 0
    for name, args, kw in calls(duration, seed):
        ok += bool(getattr(log, name)(*args, **kw))
    return ok

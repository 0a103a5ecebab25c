"""Throughput of the batched vehicle path (fcu_sim/batch.py): vehicle-seconds per wall
second and per CPU second for N vehicles flown together, full cascade, all noise on.

    python benchmarks/batch_speed.py [--sizes 1,10,100,1000] [--budget 3] [--threads 0]
                                     [--vehicle antx] [--json-only]

Each member hovers in OFFBOARD and flies its own 1 m circle (20 Hz position set-point
stream, its own seed and MPC_XY_P); per size, a short calibration run sizes the timed
stretch to about ``--budget`` wall seconds. Prints a table and JSON: the loop rates, the
numba threads, per N the sim seconds timed, wall and CPU seconds (``time.process_time``,
all threads of this process), veh-s per wall-s and per CPU-s, the build time of the batch,
and the load average (the machine is shared: compare CPU figures, not wall figures of
different runs). ``--threads 0`` uses every core.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

GOAL = 10_000.0  # veh-s per wall-s on 2 cores (issue 18)


def circles(n: int, seconds: float, period: float = 0.05) -> np.ndarray:
    t = np.arange(round(seconds / period) + 1) * period
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)[:, None]
    w = 2 * np.pi / 10.0
    rows = np.zeros((n, t.size, 3))
    rows[..., 0] = np.sin(w * t + phase) - np.sin(phase)
    rows[..., 1] = np.cos(phase) - np.cos(w * t + phase)
    rows[..., 2] = -2.0
    return rows


def measure(n: int, budget: float, vehicle: str, threads: int | None) -> dict:
    from fcu_sim.batch import Batch

    w0 = time.perf_counter()
    b = Batch.hover(vehicle, seeds=range(n), params={"MPC_XY_P": np.linspace(0.7, 1.3, n)})
    build = time.perf_counter() - w0
    b.set_stream(circles(n, 120.0), 0.05)
    b.run(0.05, threads=threads)  # compiles (or loads the cache), on the first size
    cal = 0.2
    t0 = time.perf_counter()
    b.run(cal, threads=threads)
    rate = n * cal / max(time.perf_counter() - t0, 1e-6)
    seconds = float(np.clip(round(budget * rate / n, 1), 1.0, 60.0))
    t0, c0 = time.perf_counter(), time.process_time()
    b.run(seconds, threads=threads)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    import numba

    used = numba.get_num_threads()
    assert np.all(np.isfinite(b.x)) and np.abs(b.x[:, 2] + 2.0).max() < 0.5, "a member fell"
    return {"n": n, "threads": used, "sim_seconds": seconds, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3),
            "veh_s_per_wall_s": round(n * seconds / wall, 1),
            "veh_s_per_cpu_s": round(n * seconds / cpu, 1),
            "rtf_per_vehicle": round(seconds / wall, 2), "build_s": round(build, 2),
            "load_avg_1min": round(os.getloadavg()[0], 2)}


def breakdown(vehicle: str, seconds: float = 5.0) -> dict:
    """CPU microseconds per vehicle-second, one thread: the RK4 physics alone for one
    member (:func:`rk4_inplace`) and per member of a block of LANES
    (:func:`rk4_lanes`, vectorised across members), :func:`kernels.advance` (IMU, rate
    loop, allocation, RK4) for one member, and the whole member (the batch of one)."""
    from numba import njit

    from fcu_sim import kernels
    from fcu_sim.batch import Batch
    from fcu_sim.batch_pack import from_blocks
    from fcu_sim.physics.quadrotor import LANES, rk4_inplace, rk4_lanes

    @njit
    def physics_only(x, omega, prm, f, tau, wind, dt, work, n):
        for _ in range(n):
            rk4_inplace(x, omega, prm, f, tau, wind, dt, work)

    @njit
    def physics_lanes(x, omega, prm, f, tau, wind, dt, work, og, n):
        for _ in range(n):
            rk4_lanes(x, omega, prm, f, tau, wind, dt, work, og)

    b = Batch.hover(vehicle, seeds=range(LANES))
    b.set_stream(circles(LANES, 120.0), 0.05)
    b.run(0.5, threads=1)
    g, k = b._g, 0
    ticks = round(seconds / b.dt)
    block = tuple(a[0].copy() for a in g["body"])
    og = np.zeros(LANES, dtype=np.int64)
    lanes_work = np.empty((5, block[0].size))
    physics_lanes(*block, b.dt, lanes_work, og, 10)
    c0 = time.process_time()
    physics_lanes(*block, b.dt, lanes_work, og, ticks)
    rk4_lanes_t = (time.process_time() - c0) / LANES
    body = tuple(from_blocks(a, b.n)[k] for a in g["body"])
    x = body[0].copy()
    work = np.empty((5, x.size))
    physics_only(x, *body[1:], b.dt, work, 10)
    c0 = time.process_time()
    physics_only(x, *body[1:], b.dt, work, ticks)
    rk4 = time.process_time() - c0
    args = [tuple(a[k] for a in g[name]) for name in ("imu", "est", "rc", "att", "alloc")]
    adv_args = (int(b.periods[0]), b.dt, body, g["v_prev"][k], float(b.gravity[k]),
                float(b.omega_max[k]), *args, g["cmd"][k], tuple(a[k] for a in g["out"]))
    kernels.advance(b.tick, b.tick + 4, *adv_args)  # dispatch (and compile) once
    tick, end = b.tick + 4, b.tick + 4 + min(ticks, 2000)  # within one IMU noise block
    c0 = time.process_time()
    reached, _ = kernels.advance(tick, end, *adv_args)
    adv = (time.process_time() - c0) * ticks / max(reached - tick, 1)
    b2 = Batch.hover(vehicle, seeds=[0])
    b2.set_stream(circles(1, 120.0), 0.05)
    b2.run(0.5, threads=1)
    c0 = time.process_time()
    b2.run(seconds, threads=1)
    full = time.process_time() - c0
    per = 1e6 / seconds
    return {"rk4_us": round(rk4 * per, 1), "rk4_lanes_us": round(rk4_lanes_t * per, 1),
            "advance_us": round(adv * per, 1), "full_member_us": round(full * per, 1),
            "note": "CPU us per vehicle-second, one thread (rk4_lanes: per member of a "
                    f"block of {LANES})"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,10,100,1000")
    ap.add_argument("--budget", type=float, default=3.0, help="wall seconds per size")
    ap.add_argument("--threads", type=int, default=0, help="numba threads (0: all cores)")
    ap.add_argument("--vehicle", default="antx")
    ap.add_argument("--breakdown", action="store_true",
                    help="also time RK4 / rate loop / whole member per vehicle-second")
    ap.add_argument("--json-only", action="store_true")
    a = ap.parse_args()
    try:
        sizes = [int(s) for s in a.sizes.split(",")]
    except ValueError:
        sys.exit(f"batch_speed: --sizes {a.sizes!r}: comma-separated integers, e.g. 1,10,100")
    if not sizes or min(sizes) < 1 or a.budget <= 0 or a.threads < 0:
        sys.exit("batch_speed: --sizes >= 1, --budget > 0, --threads >= 0")
    import numba

    from fcu_sim.vehicle import load_vehicle

    threads = a.threads or None
    v = load_vehicle(a.vehicle)
    rows = [measure(n, a.budget, a.vehicle, threads) for n in sizes]
    out = {"vehicle": a.vehicle, "physics_hz": v.rates.physics_hz,
           "inner_hz": v.rates.inner_hz, "outer_hz": v.rates.outer_hz,
           "vision_hz": v.vision.rate_hz, "setpoint_hz": 20.0,
           "numba_threads_max": numba.config.NUMBA_NUM_THREADS, "cpu_count": os.cpu_count(),
           "goal_veh_s_per_wall_s": GOAL, "sizes": rows}
    if a.breakdown:
        out["breakdown"] = breakdown(a.vehicle)
    if not a.json_only:
        print(f"{a.vehicle}: physics {v.rates.physics_hz:g} Hz, inner {v.rates.inner_hz:g} Hz, "
              f"outer {v.rates.outer_hz:g} Hz, vision {v.vision.rate_hz:g} Hz; "
              f"up to {out['numba_threads_max']} threads (one per block of members at most)")
        print(f"{'N':>6} {'thr':>3} {'sim s':>6} {'wall s':>7} {'CPU s':>7} {'veh-s/wall-s':>13} "
              f"{'veh-s/CPU-s':>12} {'build s':>8} {'load':>5}")
        for r in rows:
            print(f"{r['n']:>6} {r['threads']:>3} {r['sim_seconds']:>6} {r['wall_s']:>7} "
                  f"{r['cpu_s']:>7} "
                  f"{r['veh_s_per_wall_s']:>13} {r['veh_s_per_cpu_s']:>12} "
                  f"{r['build_s']:>8} {r['load_avg_1min']:>5}")
    print(json.dumps(out, indent=None if a.json_only else 1))


if __name__ == "__main__":
    main()

"""Real-time factor of the in-process harness: one vehicle, 1 kHz physics, full cascade and
estimator, all noise on, hovering in offboard with a 20 Hz set-point stream.

    python benchmarks/sim_speed.py [--vehicle antx] [--seconds 60] [--profile]

Prints JSON: the loop rates (physics, inner = IMU/attitude/rate, outer = position), sim
seconds per wall second (real-time factor) and per CPU second of this process
(``time.process_time``: what the harness costs, whatever else the machine runs), and with
``--profile`` the functions where the time goes (cProfile).  ``--repeats k`` times k
stretches and reports each and the median.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import time

import numpy as np

from fcu_sim.harness import Simulation
from learnfly.px4 import NavState


def prepared(vehicle: str, seed: int) -> Simulation:
    sim = Simulation.create(vehicle, seed=seed)
    sim.arm()
    sim.takeoff(2.0)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.start_offboard()
    hold = sim.estimate.position.copy()
    sim.stream_position(lambda t: hold + np.array([0.3 * np.sin(t), 0.0, 0.0]))
    sim.run(1.0)
    return sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="antx")
    ap.add_argument("--seconds", type=float, default=60.0, help="sim seconds to time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="timed stretches of --seconds")
    ap.add_argument("--profile", action="store_true", help="also print a cProfile summary")
    args = ap.parse_args()
    sim = prepared(args.vehicle, args.seed)  # also compiles/loads the jitted kernels
    walls, cpus = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run(args.seconds)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall, cpu = float(np.median(walls)), float(np.median(cpus))
    result = {
        "vehicle": args.vehicle,
        "physics_hz": sim.vehicle.rates.physics_hz,
        "inner_hz": sim.vehicle.rates.inner_hz,
        "outer_hz": sim.vehicle.rates.outer_hz,
        "sim_seconds": args.seconds,
        "wall_seconds": round(wall, 3),
        "cpu_seconds": round(cpu, 3),
        "real_time_factor": round(args.seconds / wall, 1),
        "real_time_factor_cpu": round(args.seconds / cpu, 1),
        "cpu_share": round(cpu / wall, 3),  # < 1: the process waited for a core
        "stretches_rtf_wall": [round(args.seconds / w, 1) for w in walls],
        "stretches_rtf_cpu": [round(args.seconds / c, 1) for c in cpus],
        "goal": 100.0,
    }
    print(json.dumps(result, indent=1))
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        sim.run(min(args.seconds, 20.0))
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(15)
        print(out.getvalue())


if __name__ == "__main__":
    main()

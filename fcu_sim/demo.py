"""In-process demo flight: take off, fly the eight-shape of eq. (9.13) once through 20 Hz
offboard position set-points, land, and print what happened.

    python -m fcu_sim.demo [--vehicle antx] [--laps 1] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fcu_sim.harness import Simulation
from learnfly.px4 import LandedState, NavState
from learnfly.trajectory import EightShape


def fly_eight(vehicle: str = "antx", laps: int = 1, seed: int = 0, verbose: bool = True) -> dict:
    """Fly the eight once in-process; returns e_pos (eq. 9.11) and flight facts."""
    say = print if verbose else (lambda *a, **k: None)
    sim = Simulation.create(vehicle, seed=seed)
    ref = EightShape(laps=laps)
    wall0 = time.perf_counter()
    say(f"[{sim.t:6.2f} s] {vehicle}: arming and taking off to 2 m")
    assert sim.arm(), list(sim.commander.messages)
    sim.takeoff(ref.altitude)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    start = ref.start
    sim.start_offboard()
    sim.stream_position(lambda t: start, yaw=0.0)
    sim.run_until(lambda s: np.linalg.norm(s.truth.position[:2] - start[:2]) < 0.05, 20.0)
    sim.run(2.0)
    say(f"[{sim.t:6.2f} s] hovering at the start {np.round(start, 2)}, flying the eight "
        f"({ref.duration:.1f} s)")
    t0 = sim.t + 0.05
    log_t, log_p = [], []
    sim.stream_position(lambda t: ref.position(np.array([t - t0]))[0], yaw=0.0)
    sim.add_task(0.05, lambda s, t: (log_t.append(t - t0), log_p.append(s.truth.position.copy())),
                 "log")
    sim.run(ref.duration + 1.0)
    sim.remove_task("log")
    t = np.array(log_t)
    p = np.array(log_p)
    keep = (t >= 0) & (t <= ref.duration)
    p_d = ref.position(t[keep])
    from learnfly.metrics import e_pos

    err = e_pos(p[keep, :2], p_d[:, :2])
    say(f"[{sim.t:6.2f} s] eight done: e_pos = {100 * err:.1f} cm (eq. 9.11, no learning yet)")
    sim.land()
    sim.remove_task("offboard")
    sim.run_until(lambda s: s.landed_state == LandedState.ON_GROUND, 15.0)
    sim.run_until(lambda s: not s.armed, 5.0)
    wall = time.perf_counter() - wall0
    say(f"[{sim.t:6.2f} s] landed, disarmed: {not sim.armed}; {sim.t:.0f} s of flight in "
        f"{wall:.1f} s wall ({sim.t / wall:.0f}x real time)")
    return {"e_pos": err, "sim_time": sim.t, "disarmed": not sim.armed}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fcu_sim.demo", description=__doc__)
    ap.add_argument("--vehicle", default="antx")
    ap.add_argument("--laps", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    fly_eight(args.vehicle, args.laps, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

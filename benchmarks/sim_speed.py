"""Real-time factor of the in-process harness: one vehicle, 1 kHz physics, full cascade and
estimator, all noise on, hovering in offboard with a 20 Hz set-point stream.

    python benchmarks/sim_speed.py [--vehicle antx] [--seconds 60] [--inner-hz 1000]
                                   [--baseline REF [--rounds 2] [--compare-seconds 60]]
                                   [--profile]

Prints JSON: the loop rates (physics, inner = IMU/attitude/rate, outer = position), sim
seconds per wall second (real-time factor) and per CPU second of this process
(``time.process_time``: what the harness costs, whatever else the machine runs), and with
``--profile`` the functions where the time goes (cProfile). ``--repeats k`` times k
stretches and reports each and the median.

``--baseline REF`` (a git commit, e.g. the one before a change) measures before and after
in one run: it checks REF out into a temporary ``git worktree``, runs this benchmark in
child processes against REF's code and this tree's code interleaved (A/B/A/B, ``--rounds``
pairs), and flies the same seeded ``--compare-seconds`` flight in both to report the largest
difference of the true state, the position estimate and the motor commands.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def prepared(vehicle: str, seed: int, inner_hz: float | None = None,
             physics_hz: float | None = None):
    from fcu_sim.harness import Simulation
    from fcu_sim.vehicle import load_vehicle
    from learnfly.px4 import NavState

    v = load_vehicle(vehicle)
    if inner_hz or physics_hz:
        r = v.rates
        v = replace(v, rates=replace(r, inner_hz=inner_hz or r.inner_hz,
                                     physics_hz=physics_hz or r.physics_hz))
    sim = Simulation(v, seed=seed)
    sim.arm()
    sim.takeoff(2.0)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.start_offboard()
    hold = sim.estimate.position.copy()
    sim.stream_position(lambda t: hold + np.array([0.3 * np.sin(t), 0.0, 0.0]))
    sim.run(1.0)
    return sim


def measure(args: argparse.Namespace) -> dict:
    sim = prepared(args.vehicle, args.seed, args.inner_hz, args.physics_hz)  # also compiles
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
        "goal": 300.0,
    }
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        sim.run(min(args.seconds, 20.0))
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(15)
        result["profile"] = out.getvalue()
    return result


def trajectory(args: argparse.Namespace, path: str) -> None:
    """Fly the benchmark flight for ``--compare-seconds`` and save, every 10 ms, the true
    state (17), the position estimate (3) and the motor commands (4)."""
    sim = prepared(args.vehicle, args.seed, args.inner_hz, args.physics_hz)
    rows = []
    for _ in range(round(args.compare_seconds / 0.01)):
        sim.run(0.01)
        rows.append(np.concatenate([sim.body.x, sim.estimate.position, sim.autopilot.motors]))
    np.save(path, np.array(rows))


def _child(tree: Path, args: argparse.Namespace, extra: list[str]) -> str:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--vehicle", args.vehicle,
           "--seconds", str(args.seconds), "--seed", str(args.seed), "--repeats",
           str(args.repeats), "--compare-seconds", str(args.compare_seconds)]
    if args.inner_hz:
        cmd += ["--inner-hz", str(args.inner_hz)]
    if args.physics_hz:
        cmd += ["--physics-hz", str(args.physics_hz)]
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(cmd + extra, env=env, cwd=tree, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"sim_speed: the run against {tree} failed:\n{out.stderr[-2000:]}")
    return out.stdout


def before_after(args: argparse.Namespace) -> dict:
    """A/B against ``args.baseline`` checked out in a temporary git worktree."""
    with tempfile.TemporaryDirectory(prefix="sim_speed_") as tmp:
        base = Path(tmp) / "baseline"
        add = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                              args.baseline], capture_output=True, text=True)
        if add.returncode != 0:
            sys.exit(f"sim_speed: --baseline {args.baseline}: {add.stderr.strip()}")
        try:
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for _ in range(args.rounds):  # interleaved A/B/A/B
                for key, tree in (("before", base), ("after", ROOT)):
                    runs[key].append(json.loads(_child(tree, args, ["--json-only"])))
            diff = {}
            if args.compare_seconds > 0:
                paths = {k: str(Path(tmp) / f"{k}.npy") for k in runs}
                _child(base, args, ["--trajectory", paths["before"]])
                _child(ROOT, args, ["--trajectory", paths["after"]])
                a, b = np.load(paths["before"]), np.load(paths["after"])
                d = np.abs(a - b)
                parts = {"position_m": (0, 3), "velocity_m_s": (3, 6), "quaternion": (6, 10),
                         "rates_rad_s": (10, 13), "rotor_rad_s": (13, 17),
                         "estimate_position_m": (17, 20), "motors": (20, 24)}
                diff = {k: float(d[:, i:j].max()) for k, (i, j) in parts.items()}
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           capture_output=True)

    def summary(rs: list[dict]) -> dict:
        return {"real_time_factor": round(float(np.median([r["real_time_factor"] for r in rs])), 1),
                "real_time_factor_cpu": round(float(np.median([r["real_time_factor_cpu"]
                                                               for r in rs])), 1),
                "rounds_rtf_wall": [r["real_time_factor"] for r in rs],
                "rounds_rtf_cpu": [r["real_time_factor_cpu"] for r in rs],
                "cpu_share": [r["cpu_share"] for r in rs]}

    before, after = summary(runs["before"]), summary(runs["after"])
    first = runs["after"][0]
    return {
        "vehicle": args.vehicle, "baseline": args.baseline,
        "physics_hz": first["physics_hz"], "inner_hz": first["inner_hz"],
        "outer_hz": first["outer_hz"], "sim_seconds": args.seconds,
        "before": before, "after": after,
        "speed_up_wall": round(after["real_time_factor"] / before["real_time_factor"], 2),
        "speed_up_cpu": round(after["real_time_factor_cpu"]
                              / before["real_time_factor_cpu"], 2),
        "compare_seconds": args.compare_seconds,
        "trajectory_max_abs_diff": diff,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="antx")
    ap.add_argument("--seconds", type=float, default=60.0, help="sim seconds to time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="timed stretches of --seconds")
    ap.add_argument("--inner-hz", type=float, default=None,
                    help="rate-loop rate (default: the vehicle's, 250 Hz for antx)")
    ap.add_argument("--physics-hz", type=float, default=None)
    ap.add_argument("--baseline", default=None, metavar="REF",
                    help="git commit to measure against (before/after in one run)")
    ap.add_argument("--rounds", type=int, default=2, help="A/B pairs with --baseline")
    ap.add_argument("--compare-seconds", type=float, default=60.0,
                    help="length of the trajectory comparison with --baseline (0: none)")
    ap.add_argument("--profile", action="store_true", help="also print a cProfile summary")
    ap.add_argument("--json-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--trajectory", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.seconds <= 0 or args.repeats < 1 or args.rounds < 1:
        sys.exit("sim_speed: --seconds must be > 0, --repeats and --rounds >= 1")
    if args.trajectory:
        trajectory(args, args.trajectory)
        return
    if args.baseline:
        print(json.dumps(before_after(args), indent=1))
        return
    result = measure(args)
    profile = result.pop("profile", None)
    print(json.dumps(result, indent=None if args.json_only else 1))
    if profile:
        print(profile)


if __name__ == "__main__":
    main()

"""learnfly's in-process vehicle against a peer simulator on the same 20 s circle: RotorPy's
``Environment.run`` (its ``simulate()``: rigid body, SE(3) controller, no sensors) in its
own virtual environment, interleaved A/B/A/B.

    python benchmarks/peers.py [--rotorpy-python PATH] [--seconds 20] [--rounds 2]

RotorPy is not a dependency of learnfly: install it into a separate venv
(``python -m venv .venv-rotorpy && .venv-rotorpy/bin/pip install rotorpy``) and pass its
interpreter with ``--rotorpy-python`` (or ``$ROTORPY_PYTHON``; default
``.venv-rotorpy/bin/python``). Without it the benchmark prints why it skipped and exits 0.
Prints JSON: each side's real-time factor (wall and CPU) per round, the medians and the
ratio learnfly / RotorPy at RotorPy's 1 kHz and 100 Hz step.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

ROTORPY_RUN = r"""
import json, sys, time
import numpy as np
from rotorpy.environments import Environment
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.vehicles.crazyflie_params import quad_params
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
from rotorpy.wind.default_winds import NoWind
seconds, rate = float(sys.argv[1]), float(sys.argv[2])
env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                  trajectory=ThreeDCircularTraj(radius=np.array([1.0, 1.0, 0.0]),
                                                freq=np.array([0.2, 0.2, 0.0])),
                  wind_profile=NoWind(),
                  sim_rate=rate)
t0, c0 = time.perf_counter(), time.process_time()
env.run(t_final=seconds, use_mocap=False, terminate=False, plot=False, animate_bool=False,
        verbose=False)
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}))
"""


def learnfly_circle(seconds: float) -> dict:
    """antx flies a 1 m, 0.2 Hz offboard circle at 1 kHz physics with the full cascade."""
    from fcu_sim.harness import Simulation
    from learnfly.px4 import NavState

    sim = Simulation.create("antx", seed=0)
    sim.arm()
    sim.takeoff(2.0)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    assert sim.start_offboard()
    c = sim.estimate.position.copy()
    w = 2.0 * np.pi * 0.2
    sim.stream_position(lambda t: c + np.array([np.cos(w * t) - 1.0, np.sin(w * t), 0.0]))
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(seconds)
    return {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}


def _sig(x: float) -> float:
    """``x`` to three significant digits."""
    return float(f"{x:.3g}")


def rotorpy_python(arg: str | None) -> tuple[str | None, str]:
    """The interpreter with RotorPy, or None and why not."""
    exe = arg or os.environ.get("ROTORPY_PYTHON") or str(ROOT / ".venv-rotorpy/bin/python")
    if not Path(exe).exists():
        return None, f"no RotorPy interpreter at {exe} (see --help)"
    probe = subprocess.run([exe, "-c", "import rotorpy.environments"], capture_output=True,
                           text=True)
    if probe.returncode != 0:
        return None, f"{exe} cannot import rotorpy: {probe.stderr.strip().splitlines()[-1:]}"
    return exe, ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotorpy-python", default=None, help="interpreter of RotorPy's venv")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    if args.seconds <= 0 or args.rounds < 1:
        sys.exit("peers: --seconds must be > 0 and --rounds >= 1")
    exe, why = rotorpy_python(args.rotorpy_python)
    if exe is None:
        print(json.dumps({"skipped": why}))
        return
    learnfly_circle(1.0)  # compile / load the kernels outside the timing
    runs: dict[str, list[dict]] = {"learnfly": [], "rotorpy_1000hz": [], "rotorpy_100hz": []}
    for _ in range(args.rounds):
        runs["learnfly"].append(learnfly_circle(args.seconds))
        for key, rate in (("rotorpy_1000hz", 1000.0), ("rotorpy_100hz", 100.0)):
            out = subprocess.run([exe, "-c", ROTORPY_RUN, str(args.seconds), str(rate)],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit(f"peers: RotorPy failed:\n{out.stderr[-1500:]}")
            runs[key].append(json.loads(out.stdout.strip().splitlines()[-1]))
    result: dict = {"seconds": args.seconds, "rounds": args.rounds}
    med = {}
    for key, rs in runs.items():
        med[key] = float(np.median([args.seconds / r["cpu"] for r in rs]))
        result[key] = {
            "rtf_wall": [_sig(args.seconds / r["wall"]) for r in rs],
            "rtf_cpu": [_sig(args.seconds / r["cpu"]) for r in rs],
            "median_rtf_wall": _sig(float(np.median([args.seconds / r["wall"] for r in rs]))),
            "median_rtf_cpu": _sig(med[key]),
        }
    for key in ("rotorpy_1000hz", "rotorpy_100hz"):
        result[f"ratio_cpu_vs_{key}"] = _sig(med["learnfly"] / med[key])
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

"""Three-process arena benchmark (issue 4 acceptance 4).

* mocap capture -> FCU estimator latency at ``--speed 1`` (p50, p99; target p99 <= 10 ms),
  read from fcu-sim's summary (VISION_POSITION_ESTIMATE carries the capture time);
* e_pos (eq. 9.11) of one eight-shape through the FCC's table at several ``--speed`` values,
  each with its trial-health verdict (``gcs.trial_health``: largest set-point and mocap gap
  against 2 t_ILC, airborne in OFFBOARD throughout): the highest *valid* speed whose e_pos is
  within 10 % of ``--speed 1``'s. A corrupted flight shows up as invalid, not as a number.

    python benchmarks/arena_latency.py [--speeds 1 2 4 8]

Prints JSON. Each flight starts the three processes afresh (gcs mocap, fcu-sim, fcc).
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
from pathlib import Path

from gcs.arena import load_arena
from gcs.launcher import Launcher
from gcs.learning.metrics import e_pos
from gcs.process import GcsNode, ZenohLink
from gcs.trial_health import assess
from learnfly import commands as cmds
from learnfly.trajectory import EightShape


def fly(speed: float, instance: int, workdir: Path) -> dict:
    zenoh = f"tcp/127.0.0.1:{7447 + instance}"
    run = workdir / f"speed{speed:g}"
    run.mkdir()
    launcher = Launcher(run, "antx", speed=speed, instance=instance, zenoh=zenoh,
                        fcu_extra=["--gcs-port", str(15500 + instance)])
    node = GcsNode(load_arena("flyart"), "antx", speed=speed, connect=[zenoh])
    try:
        launcher.start()
        node.start()
        while not node.wait_for_vehicle(1.0):
            launcher.check()
        link = ZenohLink(node, watch=launcher.check)
        link.advance(1.0)
        link.command(cmds.Arm())
        link.advance(1.0)
        link.command(cmds.Takeoff(altitude=2.0))
        link.advance(6.0)
        ref = EightShape()
        link.command(cmds.Goto(position=ref.start.tolist(), yaw=0.0))
        link.advance(8.0)
        t, p = ref.sampled(0.05)
        ts = link.now() + 0.5
        link.command(cmds.Table(t_ilc=0.05, U=p[:, :2], start=ts, hold_down=-2.0,
                                iteration=0))
        link.advance(ref.duration + 1.5)
        tm, pm = link.frames_since(ts)
        keep = tm <= ts + ref.duration
        err = e_pos(pm[keep, :2], ref.position(tm[keep] - ts)[:, :2])
        health = assess(ts, ts + (len(p) - 1) * 0.05, 0.05, *link.health_data(
            ts, ts + (len(p) - 1) * 0.05))
        link.command(cmds.Land())
        link.advance(8.0)
    finally:
        node.close()
        launcher.stop()
    text = (run / "fcu_sim.log").read_text()
    m = re.search(r"latency p50 ([0-9.]+) ms, p99 ([0-9.]+) ms, max ([0-9.]+) ms", text)
    keeps = re.search(r"keeps_up (\w+)", text)
    return {"speed": speed, "e_pos_m": round(err, 4), "valid": health.valid,
            "setpoint_gap_ms": round(1000 * health.setpoint_gap, 1),
            "mocap_gap_ms": round(1000 * health.mocap_gap, 1),
            "offboard_throughout": health.offboard, "invalid_because": list(health.reasons),
            "latency_p50_ms": float(m.group(1)) if m else None,
            "latency_p99_ms": float(m.group(2)) if m else None,
            "latency_max_ms": float(m.group(3)) if m else None,
            "fcu_keeps_up": keeps.group(1) == "True" if keeps else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.0, 2.0, 4.0, 8.0])
    ap.add_argument("--instance", type=int, default=91)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        rows = [fly(s, args.instance, Path(d)) for s in args.speeds]
    base = next(r for r in rows if r["speed"] == args.speeds[0])["e_pos_m"]
    ok = [r["speed"] for r in rows if r["valid"] and abs(r["e_pos_m"] / base - 1.0) <= 0.10]
    print(json.dumps({"flights": rows, "reference_speed": args.speeds[0],
                      "highest_valid_speed_with_e_pos_within_10pct": max(ok, default=None),
                      "latency_target_p99_ms": 10.0}, indent=1))


if __name__ == "__main__":
    main()

"""Three-process arena benchmark (issue 4 acceptance 4, issue 14 item 5).

* mocap capture -> FCU fusion latency, free-running at ``--speed 1`` (p50, p99, max; goal
  p99 <= 10 ms, 5 ms of which is the camera model), read from fcu-sim's summary
  (VISION_POSITION_ESTIMATE carries the capture time; fcu-sim takes the difference in sim
  time when it fuses the fix): a bounded hover (``--hover`` s of sim time), with the CPU
  time of each process beside the wall time and the load average. ``--against DIR`` runs the
  same hover, with this script, on the code in DIR (e.g. ``git archive`` of another commit)
  and prints both;
* e_pos (eq. 9.11) of one eight-shape through the FCC's table at several ``--speed`` values,
  each with its trial-health verdict (``gcs.trial_health``: largest set-point and mocap gap
  against 2 t_ILC, airborne in OFFBOARD throughout): the highest *valid* speed whose e_pos is
  within 10 % of ``--speed 1``'s. A corrupted flight shows up as invalid, not as a number.

    python benchmarks/arena_latency.py [--speeds 1 2 4 8]
    python benchmarks/arena_latency.py --latency-only [--hover 20] [--against DIR]

Prints JSON. Each flight starts the three processes afresh (gcs mocap, fcu-sim, fcc) on
ports the OS says are free.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gcs.arena import load_arena
from gcs.launcher import Launcher
from gcs.learning.metrics import e_pos
from gcs.process import GcsNode, ZenohLink
from gcs.trial_health import assess
from learnfly import commands as cmds
from learnfly.trajectory import EightShape

LATENCY = re.compile(r"latency p50 ([0-9.]+) ms, p99 ([0-9.]+) ms, max ([0-9.]+) ms "
                     r"\((\d+) samples")


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port of 127.0.0.1 the OS says is free (bind port 0, read it, close)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def arena(run: Path, speed: float) -> tuple[Launcher, GcsNode]:
    """The three processes on free ports, and the GCS node that flies them."""
    zenoh = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    ports = ["--api-bind-port", str(free_port()), "--gcs-bind-port", str(free_port()),
             "--gcs-port", str(free_port())]
    launcher = Launcher(run, "antx", speed=speed, zenoh=zenoh, api_port=free_port(),
                        fcu_extra=ports)
    return launcher, GcsNode(load_arena("flyart"), "antx", speed=speed, connect=[zenoh])


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a live process (every thread), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def latencies(log_text: str) -> dict:
    m = LATENCY.search(log_text)
    if m is None:
        return {"latency_p50_ms": None, "latency_p99_ms": None, "latency_max_ms": None,
                "latency_samples": 0}
    return {"latency_p50_ms": float(m.group(1)), "latency_p99_ms": float(m.group(2)),
            "latency_max_ms": float(m.group(3)), "latency_samples": int(m.group(4))}


def airborne(launcher, node, altitude: float) -> ZenohLink:
    """Start the arena, arm and take off to ``altitude`` m; the link once it is up there."""
    launcher.start()
    node.start()
    while not node.wait_for_vehicle(1.0):
        launcher.check()
    link = ZenohLink(node, watch=launcher.check)
    link.advance(1.0)
    link.command(cmds.Arm())
    link.advance(1.0)
    link.command(cmds.Takeoff(altitude=altitude))
    link.advance(6.0)
    return link


def hover(workdir: Path, seconds: float) -> dict:
    """Take off, hover ``seconds`` of sim time at ``--speed 1`` free-running, land: the
    fusion latency fcu-sim measured, the wall time and each process's CPU time."""
    run = workdir / "hover"
    run.mkdir()
    launcher, node = arena(run, 1.0)
    load0, wall0, cpu0 = os.getloadavg()[0], time.monotonic(), time.process_time()
    cpu = {}
    try:
        link = airborne(launcher, node, 1.5)
        link.advance(seconds)
        link.command(cmds.Land())
        link.advance(6.0)
        sim = link.now()
        cpu = {c.name: round(cpu_seconds(c.proc.pid), 2) for c in launcher.children}
    finally:
        node.close()
        wall = time.monotonic() - wall0
        launcher.stop()
    cpu["gcs_benchmark"] = round(time.process_time() - cpu0, 2)
    return {**latencies((run / "fcu_sim.log").read_text()), "sim_s": round(sim, 1),
            "wall_s": round(wall, 1), "cpu_s": cpu, "cpu_total_s": round(sum(cpu.values()), 2),
            "cpu_per_wall": round(sum(cpu.values()) / wall, 2),
            "loadavg_1min_start_end": [round(load0, 2), round(os.getloadavg()[0], 2)]}


def hover_elsewhere(code: Path, seconds: float) -> dict:
    """:func:`hover`, this script, run on the code in ``code`` (PYTHONPATH and cwd)."""
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--latency-only",
                          "--hover", f"{seconds:g}"], cwd=code, check=True,
                         env=dict(os.environ, PYTHONPATH=str(code)), capture_output=True,
                         text=True, timeout=600)
    return json.loads(out.stdout)["latency"]["this"]


def fly(speed: float, workdir: Path) -> dict:
    run = workdir / f"speed{speed:g}"
    run.mkdir()
    launcher, node = arena(run, speed)
    try:
        link = airborne(launcher, node, 2.0)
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
    keeps = re.search(r"keeps_up (\w+)", text)
    return {"speed": speed, "e_pos_m": round(err, 4), "valid": health.valid,
            "setpoint_gap_ms": round(1000 * health.setpoint_gap, 1),
            "mocap_gap_ms": round(1000 * health.mocap_gap, 1),
            "offboard_throughout": health.offboard, "invalid_because": list(health.reasons),
            **latencies(text), "fcu_keeps_up": keeps.group(1) == "True" if keeps else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.0, 2.0, 4.0, 8.0])
    ap.add_argument("--latency-only", action="store_true",
                    help="only the latency hover at --speed 1 (no e_pos flights)")
    ap.add_argument("--hover", type=float, default=20.0,
                    help="s of sim time hovering in the latency flight (3-600)")
    ap.add_argument("--against", type=Path, default=None, metavar="DIR",
                    help="also run the latency hover on the code in DIR and print both")
    args = ap.parse_args()
    if not 3.0 <= args.hover <= 600.0:
        ap.error(f"--hover {args.hover:g}: must be in [3, 600] s")
    if args.against is not None and not (args.against / "fcu_sim" / "process.py").is_file():
        ap.error(f"--against {args.against}: not a learnfly tree (no fcu_sim/process.py)")
    with tempfile.TemporaryDirectory() as d:
        latency = {"this": hover(Path(d), args.hover)}
    if args.against is not None:
        latency = {"against": {"code": str(args.against),
                               **hover_elsewhere(args.against, args.hover)}, **latency}
    latency["goal_p99_ms"] = 10.0
    if args.latency_only:
        print(json.dumps({"latency": latency}, indent=1))
        return
    with tempfile.TemporaryDirectory() as d:
        rows = [fly(s, Path(d)) for s in args.speeds]
    base = next(r for r in rows if r["speed"] == args.speeds[0])["e_pos_m"]
    ok = [r["speed"] for r in rows if r["valid"] and abs(r["e_pos_m"] / base - 1.0) <= 0.10]
    print(json.dumps({"latency": latency, "flights": rows, "reference_speed": args.speeds[0],
                      "highest_valid_speed_with_e_pos_within_10pct": max(ok, default=None)},
                     indent=1))


if __name__ == "__main__":
    main()

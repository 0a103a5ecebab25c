"""Benchmark of the ``fcu-sim`` process (issue 3, acceptance 5).

For each ``--speed`` K: start ``fcu-sim`` on its own instance, arm and take off over MAVLink
(pymavlink on the API link), hover, and measure during ``--window`` seconds of wall time

* the achieved HEARTBEAT and LOCAL_POSITION_NED rates, per second of sim time (counted
  messages / advance of ``time_boot_ms``) and per second of wall time,
* the achieved speed (sim time / wall time, from ``time_boot_ms``),
* the process's CPU use (utime + stime from ``/proc/<pid>/stat``) in % of one core,

then stop it and read its summary: "keeps up" means no slip of the real-time loop during
the whole run (take-off included), i.e. no moment at which sim time fell more than
0.25 s of wall behind and had to be re-anchored; physics steps are never skipped, a
loop that cannot keep up runs slower instead.

    .venv/bin/python benchmarks/mavlink_rates.py                    # speed 1, then a sweep
    .venv/bin/python benchmarks/mavlink_rates.py --speeds 1 4 8 --window 5
    .venv/bin/python benchmarks/mavlink_rates.py --gcs-table     # GCS link vs PX4 SITL

``--gcs-table`` counts every message on the GCS link of a vehicle on the ground for 10 s
of sim time (SYSTEM_TIME stamps) and prints each rate beside PX4 v1.14 SITL's default
(``fcu_sim.mavlink.streams.DEFAULT_RATES``).

The highest speed that keeps up depends on the machine and on its load: the result
prints the load average beside the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
HOLD = (4 << 16) | (3 << 24)
TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def measure(speed: float, instance: int, window: float, vehicle: str) -> dict:
    cmd = [sys.executable, "-m", "fcu_sim", "--vehicle", vehicle, "--instance", str(instance),
           "--speed", str(speed), "--zenoh-listen", f"tcp/127.0.0.1:{7600 + instance}"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14540 + instance}",
                                          source_system=245, source_component=190)
        import socket

        conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        if conn.wait_heartbeat(timeout=30) is None:
            raise RuntimeError("no heartbeat from fcu-sim")
        home = conn.recv_match(type="HOME_POSITION", blocking=True, timeout=10)
        conn.recv_match(type="SYS_STATUS", blocking=True, timeout=10,
                        condition="SYS_STATUS.onboard_control_sensors_health & 268435456")
        conn.mav.command_long_send(conn.target_system, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        conn.mav.command_long_send(conn.target_system, 1, 22, 0, *([float("nan")] * 6),
                                   home.altitude * 1e-3 + 2.0)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None and hb.custom_mode == HOLD and hb.base_mode & 128:
                break
        counts = {"HEARTBEAT": 0, "LOCAL_POSITION_NED": 0}
        stamps: dict[str, list[float]] = {"HEARTBEAT": [], "LOCAL_POSITION_NED": []}
        t_first = t_last = None
        cpu0, w0 = cpu_seconds(proc.pid), time.monotonic()
        while time.monotonic() - w0 < window:
            m = conn.recv_match(blocking=True, timeout=0.5)
            if m is None:
                continue
            name = m.get_type()
            if name in ("ATTITUDE", "LOCAL_POSITION_NED"):
                t_last = m.time_boot_ms * 1e-3 if t_last is None else max(
                    t_last, m.time_boot_ms * 1e-3)
                t_first = t_first if t_first is not None else t_last
            if name in counts and t_last is not None:
                counts[name] += 1
                # a HEARTBEAT has no timestamp: it gets the newest sim time seen (100 Hz)
                stamps[name].append(t_last)
        wall = time.monotonic() - w0
        cpu = cpu_seconds(proc.pid) - cpu0
        conn.close()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    slips = int(re.search(r"slips (\d+)", err).group(1))
    process_speed = float(re.search(r"achieved speed ([0-9.]+)", err).group(1))
    sim = (t_last - t_first) if t_first is not None else 0.0

    def rate(name: str) -> float:  # (n - 1) intervals between the first and last message
        ts = stamps[name]
        return (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 and ts[-1] > ts[0] else 0.0

    return {
        "speed": speed,
        "heartbeat_hz_sim": rate("HEARTBEAT"),
        "local_position_ned_hz_sim": rate("LOCAL_POSITION_NED"),
        "heartbeat_hz_wall": counts["HEARTBEAT"] / wall,
        "local_position_ned_hz_wall": counts["LOCAL_POSITION_NED"] / wall,
        "achieved_speed": sim / wall,
        "process_achieved_speed": process_speed,  # whole run, from the process's summary
        "cpu_percent_of_one_core": 100.0 * cpu / wall,
        "slips": slips,
        "keeps_up": slips == 0,
    }


def gcs_table(instance: int, span_s: float = 10.0) -> dict[str, tuple[float, float]]:
    """Measured GCS-link rates (Hz of sim time) beside PX4 SITL's, name -> (measured, px4)."""
    import socket

    from fcu_sim.mavlink.streams import DEFAULT_RATES

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cmd = [sys.executable, "-m", "fcu_sim", "--instance", str(instance), "--no-zenoh",
           "--gcs-port", str(port)]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245,
                                          source_component=190)
        if conn.wait_heartbeat(timeout=30) is None:
            raise RuntimeError("no heartbeat on the GCS link")
        start = conn.recv_match(type="SYSTEM_TIME", blocking=True, timeout=5)
        counts: dict[str, int] = {}
        while True:
            m = conn.recv_match(blocking=True, timeout=2.0)
            if m is None:
                raise RuntimeError("the GCS link went silent")
            if m.get_type() == "SYSTEM_TIME" and \
                    m.time_boot_ms - start.time_boot_ms >= span_s * 1e3:
                break
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        conn.close()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(30)
    return {name: (counts.get(name, 0) / span_s, gcs) for name, _, gcs in
            DEFAULT_RATES.values()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--vehicle", default="antx")
    p.add_argument("--instance", type=int, default=90, help="first instance number to use")
    p.add_argument("--window", type=float, default=10.0, help="wall seconds measured per run")
    p.add_argument("--retries", type=int, default=1,
                   help="re-runs of a speed that slipped (a shared machine has load spikes)")
    p.add_argument("--speeds", type=float, nargs="*",
                   default=[1, 2, 4, 6, 8, 10, 12, 16, 20, 25, 30])
    p.add_argument("--gcs-table", action="store_true",
                   help="measure the GCS link's default rates for 10 s beside PX4 SITL's")
    a = p.parse_args(argv)
    if a.gcs_table:
        table = gcs_table(a.instance)
        print(f"{'message':28s} {'measured Hz':>11} {'PX4 SITL Hz':>11}")
        for name, (hz, px4) in table.items():
            print(f"{name:28s} {hz:11.1f} {px4:11g}")
        return 0
    rows = []
    print(f"# load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'speed':>6} {'HB Hz':>7} {'LPN Hz':>7} {'HB/wall':>8} {'LPN/wall':>9} "
          f"{'achieved':>9} {'(run)':>6} {'CPU %':>6} {'slips':>5}")
    highest = None
    for k, speed in enumerate(a.speeds):
        for _ in range(1 + a.retries):
            r = measure(speed, a.instance + k % 5, a.window, a.vehicle)
            if r["keeps_up"]:
                break
        rows.append(r)
        print(f"{speed:6g} {r['heartbeat_hz_sim']:7.2f} {r['local_position_ned_hz_sim']:7.2f} "
              f"{r['heartbeat_hz_wall']:8.2f} {r['local_position_ned_hz_wall']:9.2f} "
              f"{r['achieved_speed']:9.2f} {r['process_achieved_speed']:6.2f} "
              f"{r['cpu_percent_of_one_core']:6.0f} "
              f"{r['slips']:5d}", flush=True)
        if r["keeps_up"]:
            highest = speed
        elif speed > 1:
            break  # the sweep is increasing: the first failure ends it
    print(f"# highest --speed that keeps up: {highest}")
    print(f"# load average after: {os.getloadavg()[0]:.2f}")
    print(json.dumps({"runs": rows, "highest_speed_keeping_up": highest}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

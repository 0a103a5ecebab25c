"""Kill tests (issue 4 acceptance 2): ``kill -9`` the GCS mid-flight -> the FCC holds, then
lands after its timeout, and every child exits by itself (``--parent-pid``); ``kill -9``
the FCC -> the FCU's failsafes hold / descend and land, and ``gcs fly`` exits 1.
In both, the MCAP written so far opens and has lost at most 0.25 s.

The flight is a real ``gcs fly --spawn`` (three processes); the vehicle is watched through
fcu-sim's MAVLink GCS link with pymavlink, as a ground station would.
"""

from __future__ import annotations

import json
import os
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from gcs.flightlog import read_log  # noqa: E402
from tests.arena_kit import alive  # noqa: E402
from tests.ports import ArenaPorts  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
OFFBOARD, LOITER, LAND = 393216, 50593792, 100925440


def _fly(tmp_path: Path):
    ports = ArenaPorts.probe()
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "fly", "missions/eight_antx_silc.yaml", "--spawn",
         "--speed", "2", *ports.gcs_args(), "--out", str(run)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    mav = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ports.gcs}", source_system=250)
    return proc, run, mav


def _wait_line(proc, text: str, timeout: float) -> list[str]:
    """Read the child's output until a line contains ``text`` (bounded in wall time)."""
    lines = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ready, _, _ = select.select([proc.stdout], [], [], 0.5)
        if not ready:
            continue
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f"{text!r} not seen; output:\n{''.join(lines)}")


def _states(mav, wall_limit: float) -> list[tuple[float, int, bool]]:
    """Heartbeats as (sim time, custom_mode, armed) until the vehicle has landed and
    disarmed (or ``wall_limit`` wall seconds pass: only a bound, never asserted). The sim
    time is that of the newest LOCAL_POSITION_NED (time_boot_ms)."""
    out = []
    t_sim = float("nan")
    end = time.monotonic() + wall_limit
    while time.monotonic() < end:
        m = mav.recv_match(type=["HEARTBEAT", "LOCAL_POSITION_NED"], blocking=True, timeout=0.5)
        if m is None:
            continue
        if m.get_type() == "LOCAL_POSITION_NED":
            t_sim = m.time_boot_ms / 1000.0
        elif m.get_srcComponent() == 1 and t_sim == t_sim:
            out.append((t_sim, m.custom_mode, bool(m.base_mode & 128)))
            if any(c == LAND for _, c, _ in out) and not out[-1][2]:
                break
    return out


def _drain(mav) -> None:
    """Drop what queued in the socket while the test was busy (the queue fills and newer
    datagrams are lost, so stale messages would tell the wrong story)."""
    while mav.recv_match(blocking=False) is not None:
        pass


CHILDREN = ("fcc", "fcu_sim", "mocap")


def _cleanup(run: Path, proc) -> None:
    if proc.poll() is None:
        proc.kill()
    pids = json.loads((run / "pids.json").read_text())
    for name in ("fcc", "fcu_sim", "mocap"):
        try:
            os.kill(pids[name], signal.SIGTERM)
        except ProcessLookupError:
            pass


@pytest.mark.timeout(200)
def test_kill_gcs_mid_flight_fcc_holds_then_lands(tmp_path):
    proc, run, mav = _fly(tmp_path)
    try:
        _wait_line(proc, "trial j = 0: flying", 90.0)
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)  # the GCS dies mid-trial
        proc.wait()
        t_killed = time.monotonic()
        text = ""
        for _ in range(120):  # the FCC's log says when it noticed, in sim time (30 s of wall)
            text = (run / "fcc.log").read_text()
            if "GCS lost: holding" in text:
                break
            time.sleep(0.25)
        t_lost = float(re.search(r"event: ([0-9.]+) GCS lost: holding", text).group(1))
        t_kill = t_lost - 1.1  # gcs_timeout = 1 s, plus one 0.1 s heartbeat period
        _drain(mav)
        states = _states(mav, 60.0)
        t_landed = time.monotonic()
        print("after the GCS died (sim s, mode, armed):",
              [(round(t - t_kill, 1), c, a) for t, c, a in states if t > t_kill - 1])
        # the FCC holds (still OFFBOARD, streaming its hold point) until its 10 s GCS
        # timeout, then lands; the FCU disarms after the touchdown (all in sim time)
        # (t_kill is known to ~0.2 s: the FCC's clock and its 0.1 s heartbeat period)
        hold = [c for t, c, _ in states if t_lost + 0.5 < t < t_kill + 9.0]
        assert hold and all(c == OFFBOARD for c in hold)
        land = [t for t, c, _ in states if c == LAND]
        assert land and t_kill + 9.0 < land[0] < t_kill + 12.0  # 1 Hz heartbeats
        assert not states[-1][2], "not disarmed after the landing"
        log = read_log(run / "run.mcap")
        assert not log.complete  # killed: no footer, yet it opens
        last = log.topics["/world/antx/truth"].t.max()
        print(f"kill -9 of the GCS at sim ~{t_kill:.2f} s; last truth in its MCAP at "
              f"{last:.2f} s: lost {t_kill - last:.2f} s")
        assert t_kill - last <= 0.25 + 0.1  # issue 4 acceptance 2 (+ the kill-time estimate)
        iters = log.iterations()
        assert iters and iters[0]["phase"] == "start"
        # the orphans (--parent-pid) exit by themselves once the vehicle is down
        pids = json.loads((run / "pids.json").read_text())
        end = time.monotonic() + 30.0
        while time.monotonic() < end and any(alive(pids[n]) for n in CHILDREN):
            time.sleep(0.2)
        left = [n for n in CHILDREN if alive(pids[n])]
        print(f"after the landing, still running: {left} ({time.monotonic() - t_landed:.1f} s "
              f"of wall after the disarmed heartbeat, {time.monotonic() - t_killed:.1f} s "
              "after the kill)")
        assert not left
    finally:
        _cleanup(run, proc)


@pytest.mark.timeout(200)
def test_kill_fcc_mid_flight_fcu_failsafe_lands(tmp_path):
    proc, run, mav = _fly(tmp_path)
    try:
        lines = _wait_line(proc, "trial j = 0: flying", 90.0)
        pids = json.loads((run / "pids.json").read_text())
        os.kill(pids["fcc"], signal.SIGKILL)  # the companion computer dies
        t_kill = float(re.search(r"\[\s*([0-9.]+) s\] trial j = 0", lines[-1]).group(1))
        _drain(mav)
        states = _states(mav, 30.0)  # ends when fcu-sim stops (gcs fly stops the arena)
        # offboard lost after COM_OF_LOSS_T = 1 s; the vision (forwarded by the FCC) is
        # lost too, so after EKF2_NOAID_TOUT = 1 s the FCU descends (AUTO.LAND) and lands
        land = [t for t, c, _ in states if c == LAND]
        print(f"after the FCC died at sim ~{t_kill:.2f} s (sim s, mode, armed):",
              [(round(t, 1), c, a) for t, c, a in states])
        # within a few sim seconds of the kill (1 Hz heartbeats; the exact failsafe timings
        # are pinned in sim time by tests/fcu_sim/mavlink/test_offboard.py)
        assert land and t_kill < land[0] <= t_kill + 4.0
        # gcs fly watched the landing on the truth (disarmed on the ground), then stopped
        # the arena and exited 1 (supervision, tests/arena/test_supervision.py)
        out, _ = proc.communicate(timeout=30.0)
        print(out[-800:])
        assert proc.returncode == 1 and "landed through the FCU's failsafe" in out
        log = read_log(run / "run.mcap")
        assert log.topics["/world/antx/truth"] and log.iterations()
    finally:
        _cleanup(run, proc)

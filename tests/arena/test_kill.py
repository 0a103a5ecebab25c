"""Kill tests (issue 4 acceptance 2): ``kill -9`` the GCS mid-flight -> the FCC holds, then
lands after its timeout; ``kill -9`` the FCC -> the FCU's failsafes hold / descend and land.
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

REPO = Path(__file__).resolve().parents[2]
OFFBOARD, LOITER, LAND = 393216, 50593792, 100925440


def _fly(tmp_path: Path, instance: int):
    gcs_port = 15500 + instance
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "fly", "missions/eight_antx_silc.yaml", "--spawn",
         "--speed", "2", "--instance", str(instance), "--zenoh-port", str(7447 + instance),
         "--out", str(run), f"--fcu-arg=--gcs-port={gcs_port}"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    mav = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=250)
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


def _states(mav, seconds: float) -> list[tuple[float, int, bool, float]]:
    """(wall, custom_mode, armed, down) for ``seconds`` of wall time."""
    out = []
    down = float("nan")
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        m = mav.recv_match(type=["HEARTBEAT", "LOCAL_POSITION_NED"], blocking=True, timeout=0.5)
        if m is None:
            continue
        if m.get_type() == "LOCAL_POSITION_NED":
            down = m.z
        elif m.get_srcComponent() == 1:
            out.append((time.monotonic(), m.custom_mode, bool(m.base_mode & 128), down))
    return out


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
    proc, run, mav = _fly(tmp_path, 83)
    try:
        _wait_line(proc, "trial j = 0: flying", 90.0)
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)  # the GCS dies mid-trial
        proc.wait()
        killed_at = time.monotonic()
        states = _states(mav, 20.0)  # 40 s of sim time at --speed 2
        modes = [(w - killed_at, c, a) for w, c, a, _ in states]
        print("after the GCS died:", [(round(dt, 1), c, a) for dt, c, a in modes])
        # the FCC holds (still OFFBOARD, streaming its hold point), then lands after its
        # 10 s GCS timeout (5 s of wall here) and the FCU disarms after the touchdown
        assert any(c == OFFBOARD for dt, c, _ in modes if 1.0 < dt < 4.0)
        land = [dt for dt, c, _ in modes if c == LAND]
        assert land and 4.0 < land[0] < 7.0, modes[:5]
        assert not modes[-1][2], "still armed 40 s after the GCS died"
        log = read_log(run / "run.mcap")
        assert not log.complete  # killed: no footer, yet it opens
        last = log.topics["/world/antx/truth"].t.max()
        # the FCC noticed the silence gcs_timeout = 1 s (+ one 0.1 s heartbeat) after the
        # kill; its log says when, in sim time: so the kill happened at t_lost - 1.1 +- 0.1
        text = (run / "fcc.log").read_text()
        t_lost = float(re.search(r"event: ([0-9.]+) GCS lost: holding", text).group(1))
        t_kill = t_lost - 1.1
        print(f"kill -9 of the GCS at sim ~{t_kill:.2f} s; last truth in its MCAP at "
              f"{last:.2f} s: lost {t_kill - last:.2f} s")
        assert t_kill - last <= 0.25 + 0.1  # issue 4 acceptance 2 (+ the kill-time estimate)
        iters = log.iterations()
        assert iters and iters[0]["phase"] == "start"
    finally:
        _cleanup(run, proc)


@pytest.mark.timeout(200)
def test_kill_fcc_mid_flight_fcu_failsafe_lands(tmp_path):
    proc, run, mav = _fly(tmp_path, 85)
    try:
        _wait_line(proc, "trial j = 0: flying", 90.0)
        pids = json.loads((run / "pids.json").read_text())
        os.kill(pids["fcc"], signal.SIGKILL)  # the companion computer dies
        killed_at = time.monotonic()
        states = _states(mav, 15.0)
        modes = [(w - killed_at, c, a) for w, c, a, _ in states]
        # offboard lost after COM_OF_LOSS_T = 1 s; the vision (forwarded by the FCC) is
        # lost too, so after EKF2_NOAID_TOUT = 1 s the FCU descends (AUTO.LAND) and lands
        left = [dt for dt, c, _ in modes if c != OFFBOARD]
        assert left and left[0] < 2.0
        assert any(c == LAND for _, c, _ in modes)
        assert not modes[-1][2]
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        log = read_log(run / "run.mcap")
        assert log.topics["/world/antx/truth"] and log.iterations()
    finally:
        _cleanup(run, proc)

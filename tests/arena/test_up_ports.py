"""``gcs up`` leaves the API link to the user (issue 17, item 8): the FCC listens on
fcu-sim's onboard link (PX4 SITL's onboard port), so a script of one's own binds the API
port (PX4 SITL's offboard port, where MAVSDK listens) and hears the autopilot; the banner
names the ports the arena really uses. Every port is probed (tests/ports.py)."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from tests.ports import free_port  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("clock", ["--free-run", "--lockstep"])
def test_up_banner_names_its_ports_and_the_api_link_is_free(tmp_path, clock):
    """Free-running (MAVSDK's FCC) and lockstep (the FCC's tick exchange on the onboard
    link: the banner comes only once the lockstep arena is ready)."""
    import socket

    zenoh, api, api_bind, fcc, fcc_bind, gcs, gcs_bind = (
        free_port(socket.SOCK_STREAM), *(free_port() for _ in range(6)))
    extra = {"--api-bind-port": api_bind, "--onboard-bind-port": fcc_bind,
             "--gcs-port": gcs, "--gcs-bind-port": gcs_bind}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "up", "--vehicle", "antx", "--zenoh-port", str(zenoh),
         "--api-port", str(api), "--fcc-port", str(fcc), clock,
         *(f"--fcu-arg={k}={v}" for k, v in extra.items())],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(REPO)))
    try:
        banner, seen, end = None, [], time.monotonic() + 90
        while banner is None and time.monotonic() < end and proc.poll() is None:
            if select.select([proc.stdout], [], [], 0.5)[0]:
                line = proc.stdout.readline()
                seen.append(line)
                banner = line if line.startswith("gcs up: antx in") else None
        assert banner is not None, "".join(seen)
        print(banner)
        assert f"GCS link on udp {gcs} " in banner and "14550" not in banner
        assert f"API link on udp {api}, free for your MAVSDK script" in banner
        assert f"the FCC is on udp {fcc}." in banner
        (fcc_log,) = tmp_path.glob("runs/up-antx-*/fcc.log")
        text = fcc_log.read_text()  # the FCC found fcu-sim on its port
        assert ("FCU connected" if clock == "--free-run" else f"API link on udp 127.0.0.1:{fcc}"
                ) in text, text
        # the user's own script on the API port: no "address in use", and the autopilot
        mav = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api}", source_system=245)
        try:
            hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
            assert hb is not None and mav.target_system == 1, "no autopilot heartbeat on the API"
        finally:
            mav.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

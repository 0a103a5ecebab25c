"""Fixtures of the FCC tests."""

import os
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from tests.ports import free_port  # noqa: E402


@pytest.fixture
def autopilot():
    """A pymavlink autopilot (sysid 1, comp 1) heartbeating to the FCC's MAVSDK port (a
    free one: ``autopilot.port_for_mavsdk``)."""
    port = free_port()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                      source_component=1)
    conn.port_for_mavsdk = port
    stop = threading.Event()

    def beat() -> None:
        while not stop.is_set():
            conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                    mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
            stop.wait(0.2)
    th = threading.Thread(target=beat, daemon=True)
    th.start()
    yield conn
    stop.set()
    th.join()
    conn.close()

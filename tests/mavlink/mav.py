"""pymavlink helpers for the tests: a GCS-like client on the API link of an instance."""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

NAN = math.nan


class Client:
    """MAVLink client listening where fcu-sim instance ``i`` sends (API 14540+i)."""

    def __init__(self, instance: int, port: int | None = None, **kw):
        self.instance = instance
        port = port if port is not None else 14540 + instance
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245,
                                               source_component=190, **kw)
        self.mav = self.conn.mav
        hb = self.conn.wait_heartbeat(timeout=20)
        assert hb is not None, "no heartbeat from fcu-sim"
        self.sysid = self.conn.target_system

    def close(self):
        self.conn.close()

    def recv(self, mtype, timeout: float = 5.0, cond=None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.conn.recv_match(type=mtype, blocking=True, timeout=0.2)
            if m is not None and (cond is None or cond(m)):
                return m
        return None

    def latest(self, mtype, timeout: float = 5.0):
        """The newest message of a type (drains what is queued first)."""
        self.drain()
        return self.recv(mtype, timeout)

    def drain(self):
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def command(self, command: int, *params: float, timeout: float = 5.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.sysid, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)

    def set_mode(self, main: int, sub: int = 0):
        return self.command(176, 1, main, sub)

    def position_target(self, mask: int, p=(0, 0, 0), v=(0, 0, 0), a=(0, 0, 0), yaw=0.0,
                        yaw_rate=0.0, frame: int = 1):
        self.mav.set_position_target_local_ned_send(0, self.sysid, 1, frame, mask, *p, *v, *a,
                                                    yaw, yaw_rate)

    def local_position(self, timeout: float = 5.0):
        m = self.latest("LOCAL_POSITION_NED", timeout)
        return None if m is None else (m.x, m.y, m.z)

    def heartbeat(self, timeout: float = 5.0):
        return self.latest("HEARTBEAT", timeout)

    def custom_mode(self) -> int:
        hb = self.heartbeat()
        return hb.custom_mode

    def wait(self, pred, timeout: float, poll_type: str = "HEARTBEAT") -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.recv(poll_type, 1.0)
            if m is not None and pred(m):
                return True
        return False


OFFBOARD = 6 << 16
POSCTL = 3 << 16
HOLD = (4 << 16) | (3 << 24)
LAND = (4 << 16) | (6 << 24)
RTL = (4 << 16) | (5 << 24)
TAKEOFF = (4 << 16) | (2 << 24)

"""pymavlink helpers for the tests: a GCS-like client on the API link of an instance."""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

NAN = math.nan


class Client:
    """MAVLink client listening where fcu-sim instance ``i`` sends (API 14540+i)."""

    def __init__(self, instance: int, port: int | None = None, **kw):
        self.instance = instance
        port = port if port is not None else 14540 + instance
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245,
                                               source_component=190, **kw)
        self.mav = self.conn.mav
        # a 1 MiB receive buffer: a busy test process must not drop telemetry (and acks)
        import socket

        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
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

    def command(self, command: int, *params: float, timeout: float = 1.5, tries: int = 3):
        """COMMAND_LONG with retries (as MAVSDK: the confirmation field counts them)."""
        p = list(params) + [0.0] * (7 - len(params))
        for k in range(tries):
            self.mav.command_long_send(self.sysid, 1, command, k, *p)
            ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command)
            if ack is not None:
                return ack
        return None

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


class Streamer:
    """Sends ``self.send_fn()`` at ``rate_hz`` wall from a thread (an offboard stream)."""

    def __init__(self, fn, rate_hz: float = 20.0):
        import threading

        self.fn = fn
        self.period = 1.0 / rate_hz
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            self.fn()
            self._stop.wait(self.period)

    def stop(self):
        self._stop.set()
        self._thread.join(2.0)


def stamped(cls, *args):
    """A pymavlink message object with a header from system 245, component 190 (a GCS), as
    the endpoint's handlers receive it."""
    m = cls(*args)
    m._header = mavlink2.MAVLink_header(m.id, 0, 0, 0, 0, 245, 190)
    return m


def wait_for(pred, timeout: float, period: float = 0.02) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` wall seconds pass (for a client waiting on
    a remote state; what the test then judges is a sim-time quantity)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period)
    return pred()


def take_off(c: Client, altitude: float = 2.0, timeout: float = 30.0):
    """Arm, NAV_TAKEOFF to ``altitude`` (param7 AMSL from HOME_POSITION), wait for Hold.

    ``MIS_TAKEOFF_ALT`` is set to ``altitude`` first, as MAVSDK's ``set_takeoff_altitude``:
    PX4 raises a NAV_TAKEOFF below it to it."""
    c.mav.param_set_send(c.sysid, 1, b"MIS_TAKEOFF_ALT", altitude, 9)
    echo = c.recv("PARAM_VALUE", 5.0, cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert echo is not None and abs(echo.param_value - altitude) < 1e-6
    home = c.recv("HOME_POSITION", 10.0)
    assert home is not None
    prearm = 1 << 28  # MAV_SYS_STATUS_PREARM_CHECK: armable
    assert c.wait(lambda m: m.onboard_control_sensors_health & prearm, 10.0, "SYS_STATUS")
    ack = c.command(400, 1)
    assert ack is not None and ack.result == 0, ack
    ack = c.command(22, NAN, NAN, NAN, NAN, NAN, NAN, home.altitude * 1e-3 + altitude)
    assert ack is not None and ack.result == 0, ack
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        hb = c.recv("HEARTBEAT", 2.0)
        p = c.local_position()
        if hb is not None and hb.custom_mode == HOLD and p and abs(p[2] + altitude) < 0.05:
            return
    raise AssertionError("take-off did not complete")


def hold_stream(c: Client, target):
    """A 20 Hz stream of LOCAL_NED position set-points to ``target`` (a mutable list)."""
    mask = 0b110111111000  # position only (3576), yaw / yaw rate ignored
    return Streamer(lambda: c.position_target(mask, p=tuple(target)))


class TimeTracker:
    """Reads messages in order and remembers the newest sim time (``time_boot_ms``) seen,
    so that an event (a STATUSTEXT, a mode in a HEARTBEAT) gets a sim timestamp with the
    resolution of the 100 Hz ATTITUDE stream."""

    def __init__(self, c: Client):
        self.c = c
        self.t = 0.0

    def next(self, timeout: float = 1.0):
        m = self.c.conn.recv_match(blocking=True, timeout=timeout)
        if m is not None and hasattr(m, "time_boot_ms"):
            self.t = max(self.t, m.time_boot_ms * 1e-3)
        return m

    def until(self, pred, timeout: float):
        """First message with ``pred(m)`` -> (message, sim time), or (None, None)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.next(0.2)
            if m is not None and pred(m):
                return m, self.t
        return None, None

    def now(self, timeout: float = 2.0) -> float:
        self.c.drain()
        self.until(lambda m: m.get_type() == "ATTITUDE", timeout)
        return self.t


def statustext(m) -> str:
    if m is None or m.get_type() != "STATUSTEXT":
        return ""
    t = m.text
    return t.decode(errors="replace") if isinstance(t, bytes) else str(t)


def sim_time_of_arrival(c: Client, timeout: float = 5.0) -> float:
    """Sim time at which the endpoint handles what was sent just before this call: a
    TIMESYNC request behind it is answered with tc1 = the sim time of its handling (the
    link takes every queued datagram in the same 4 ms tick, in order)."""
    marker = int(time.monotonic_ns()) & 0x7FFFFFFFFFFF
    c.mav.timesync_send(0, marker)
    m = c.recv("TIMESYNC", timeout, cond=lambda m: m.ts1 == marker and m.tc1 != 0)
    assert m is not None, "no TIMESYNC answer"
    return m.tc1 * 1e-9

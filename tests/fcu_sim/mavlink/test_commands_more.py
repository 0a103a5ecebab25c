"""PX4's second wave of commands and stick input against a real ``fcu-sim`` over UDP
(pymavlink on the API link): POSCTL refused without MANUAL_CONTROL, then flown with it
(PX4's stick mapping: half pitch stick is 2.3 m/s forward), centred sticks hold, lost sticks
trigger ``NAV_RCL_ACT`` (1 here: hold); DO_ORBIT flies a circle (and is DENIED outside the
fence); DO_SET_HOME; PREFLIGHT_REBOOT_SHUTDOWN refused armed, a reboot on the ground
re-initialises; motor test refused armed; flight termination stops the motors."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from fcu_sim.manual_control import expo_deadzone
from tests.fcu_sim.mavlink.mav import HOLD, NAN, Client, Streamer, statustext, take_off

INSTANCE = 86
ORBIT_MODE = (3 << 16) | (1 << 24)
POSCTL = 3 << 16


def _track(c: Client, seconds: float) -> list:
    """LOCAL_POSITION_NED messages for ``seconds`` of sim time."""
    first = c.recv("LOCAL_POSITION_NED", 5.0)
    out = [first]
    while out[-1].time_boot_ms - first.time_boot_ms < seconds * 1e3:
        m = c.recv("LOCAL_POSITION_NED", 5.0)
        assert m is not None
        out.append(m)
    return out


def _sticks(c: Client, stick: dict):
    return Streamer(lambda: c.mav.manual_control_send(c.sysid, stick["x"], 0, stick["z"], 0,
                                                      0), rate_hz=20.0)


@pytest.mark.timeout(150)
def test_sticks_orbit_home_reboot_motor_test_and_termination(fcu_sim):
    sim = fcu_sim(INSTANCE, "--no-zenoh", "--speed", "2", "--no-gcs-link",
                  "--param", "NAV_RCL_ACT=1")  # stick loss: hold (2, return, is unit-tested)
    c = Client(INSTANCE, port=sim.ports.api)
    try:
        take_off(c, 2.0)
        home = c.recv("HOME_POSITION", 5.0)
        ack = c.command(192, -1, 1, 0, NAN, home.latitude * 1e-7 + 3.6e-5,
                        home.longitude * 1e-7, NAN)  # DO_REPOSITION 4 m north
        assert ack is not None and ack.result == 0
        assert c.wait(lambda m: m.x > 3.5 and abs(m.vx) < 0.05, 20.0,
                      "LOCAL_POSITION_NED"), c.local_position()
        assert c.set_mode(3).result == 1  # POSCTL without manual input: refused
        stick = {"x": 0, "z": 500}
        s = _sticks(c, stick)
        try:
            time.sleep(0.3)
            assert c.set_mode(3).result == 0
            assert c.wait(lambda m: m.custom_mode == POSCTL, 5.0)
            stick["x"] = -500  # half back: MPC_VEL_MANUAL x expo_deadzone(0.5, 0.6, 0.1)
            want = 10.0 * expo_deadzone(0.5, 0.6, 0.1)
            track = _track(c, 2.5)
            vx = -min(m.vx for m in track)
            stick["x"] = 0
            time.sleep(0.2)
            track = _track(c, 6.0)
            still = track[-30:]
            drift = max(math.hypot(m.x - still[0].x, m.y - still[0].y) for m in still)
            print(f"POSCTL: half stick {vx:.2f} m/s (PX4 mapping {want:.2f}); centred "
                  f"sticks drift {drift:.3f} m over the last second")
            assert vx == pytest.approx(want, abs=0.25) and drift < 0.05
        finally:
            s.stop()
        text = c.recv("STATUSTEXT", 5.0, cond=lambda m: "manual control lost" in statustext(m))
        assert text is not None  # NAV_RCL_ACT = 1 (set at start): hold, and fly on
        assert c.wait(lambda m: m.custom_mode == HOLD, 5.0)

        ack = c.command(34, 10.0, 1.0, 0, NAN, NAN, NAN, NAN)  # a 10 m orbit: outside
        assert ack.result == 2
        ack = c.command(34, 1.5, 1.0, 0, NAN, NAN, NAN, NAN)  # about here, 1 m/s
        assert ack is not None and ack.result == 0, ack
        centre = c.local_position()
        assert c.wait(lambda m: m.custom_mode == ORBIT_MODE, 5.0)
        track = _track(c, 16.0)[-300:]  # the last 10 s (30 Hz)
        r = [math.hypot(m.x - centre[0], m.y - centre[1]) for m in track]
        v = [math.hypot(m.vx, m.vy) for m in track]
        print(f"DO_ORBIT r 1.5 m, 1 m/s: radius {min(r):.2f}..{max(r):.2f} m, speed "
              f"{np.mean(v):.2f} m/s")
        # the position loop tracks a moving circle ~10 % wide (1.65 m at 1 m/s, measured)
        assert 1.2 < min(r) and max(r) < 1.8 and np.mean(v) == pytest.approx(1.0, abs=0.2)

        ack = c.command(179, 1)  # DO_SET_HOME at the current position
        assert ack is not None and ack.result == 0
        home = c.recv("HOME_POSITION", 5.0)
        here = c.local_position()
        assert math.hypot(home.x - here[0], home.y - here[1]) < 0.5
        assert c.command(246, 1).result == 1  # reboot armed: TEMPORARILY_REJECTED
        assert c.command(209, 1, 0, 10, 1, 1).result == 2  # motor test armed: DENIED
        ack = c.command(185, 1)  # flight termination
        assert ack is not None and ack.result == 0
        assert c.wait(lambda m: not m.base_mode & 128, 5.0)  # motors off
        assert c.wait(lambda m: m.landed_state == 1, 15.0, "EXTENDED_SYS_STATE")
        assert c.command(209, 1, 0, 10, 1, 1).result == 0  # on the ground, disarmed
        assert c.command(246, 2).result == 3  # shutdown: not emulated
        c.drain()
        assert c.command(246, 1).result == 0  # reboot
        text = c.recv("STATUSTEXT", 5.0, cond=lambda m: "Reboot" in statustext(m))
        assert text is not None
        hb = c.heartbeat()
        assert not hb.base_mode & 128 and hb.custom_mode == HOLD
        assert sim.alive()
    finally:
        c.close()

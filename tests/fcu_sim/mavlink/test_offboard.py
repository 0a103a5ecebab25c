"""Acceptance 2 (pymavlink level): every type_mask combination PX4 documents, BODY_NED
velocity, attitude + thrust set-points, invalid set-points refused and counted, mode-change
acks.

The type_mask grid is PX4's offboard documentation for multicopters: position, velocity,
acceleration, position + velocity, position + velocity + acceleration, each with yaw, yaw
rate, both or neither; LOCAL_NED for all, BODY_NED for velocity and acceleration. The
check is the POSITION_TARGET_LOCAL_NED echo of the set-point the controllers track.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tests.fcu_sim.mavlink.mav import (
    HOLD,
    NAN,
    OFFBOARD,
    Client,
    Streamer,
    TimeTracker,
    hold_stream,
    sim_time_of_arrival,
    statustext,
    take_off,
)

P_IGN, V_IGN, A_IGN = 0b111, 0b111000, 0b111000000
YAW_IGN, RATE_IGN = 1024, 2048
GROUPS = {
    "position": V_IGN | A_IGN,
    "velocity": P_IGN | A_IGN,
    "acceleration": P_IGN | V_IGN,
    "position+velocity": A_IGN,
    "position+velocity+acceleration": 0,
}
YAWS = {"yaw": RATE_IGN, "yaw_rate": YAW_IGN, "both": 0, "neither": YAW_IGN | RATE_IGN}


def echo_after(c: Client, stream: Streamer, send, mask_expected: int, timeout: float = 3.0,
               x: float | None = None):
    """Make the (never interrupted) offboard ``stream`` send ``send``; wait until the
    echo shows ``mask_expected`` (and position x = ``x`` if given) and return it."""
    stream.fn = send
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = c.recv("POSITION_TARGET_LOCAL_NED", 1.0)
        if m is not None and m.type_mask == mask_expected and (
                x is None or abs(m.x - x) < 1e-6):
            return m
    return None


@pytest.mark.timeout(150)
def test_type_mask_grid_body_ned_attitude_and_refusals(fcu_sim):
    sim = fcu_sim(21, "--speed", "3", "--seed", "5", "--no-zenoh")
    c = Client(21, port=sim.ports.api)
    take_off(c, 2.0)
    hover = list(c.local_position())
    stream = hold_stream(c, hover)
    time.sleep(0.3)
    ack = c.set_mode(6)
    assert ack.result == 0  # OFFBOARD accepted with a live stream

    def at_hover():
        return c.position_target(3576, tuple(hover))

    p = (hover[0] + 0.05, hover[1] - 0.05, hover[2])
    v, a = (0.02, -0.02, 0.0), (0.03, 0.0, 0.0)
    for gname, gmask in GROUPS.items():
        for yname, ymask in YAWS.items():
            mask = gmask | ymask
            m = echo_after(c, stream, lambda mask=mask: c.position_target(mask, p, v, a, 0.1,
                                                                          0.05), mask,
                           x=None if gmask & P_IGN else p[0])
            assert m is not None, f"{gname}/{yname} (type_mask {mask}) not tracked"
            got_p, got_v = (m.x, m.y, m.z), (m.vx, m.vy, m.vz)
            got_a = (m.afx, m.afy, m.afz)
            if not gmask & P_IGN:
                np.testing.assert_allclose(got_p, p, atol=1e-6)
            if not gmask & V_IGN:
                np.testing.assert_allclose(got_v, v, atol=1e-6)
            if not gmask & A_IGN:
                np.testing.assert_allclose(got_a, a, atol=1e-6)
            if not ymask & YAW_IGN:
                assert m.yaw == pytest.approx(0.1, abs=1e-6)
            if not ymask & RATE_IGN:
                assert m.yaw_rate == pytest.approx(0.05, abs=1e-6)
            echo_after(c, stream, at_hover, 3576, 2.0, x=hover[0])  # back to hover first

    # BODY_NED velocity and acceleration: rotated by the current yaw into NED
    for gname, gmask in (("velocity", P_IGN | A_IGN), ("acceleration", P_IGN | V_IGN)):
        mask = gmask | YAW_IGN | RATE_IGN
        body = (0.05, 0.0, 0.0)
        yaw0 = c.recv("ATTITUDE").yaw
        m = echo_after(c, stream, lambda mask=mask, body=body: c.position_target(
            mask, (0, 0, 0), body, body, frame=8), mask)
        assert m is not None, f"BODY_NED {gname} not tracked"
        vec = (m.vx, m.vy) if gname == "velocity" else (m.afx, m.afy)
        np.testing.assert_allclose(vec, (0.05 * math.cos(yaw0), 0.05 * math.sin(yaw0)),
                                   atol=5e-3)  # yaw moves by < 0.1 rad meanwhile
        echo_after(c, stream, at_hover, 3576, 2.0)

    # BODY_NED with the vehicle yawed by 90°: forward is east
    echo_after(c, stream, lambda: c.position_target(2552, tuple(hover), yaw=math.pi / 2), 2552,
               2.0)
    assert c.wait(lambda m: abs(m.yaw - math.pi / 2) < 0.05, 10.0, "ATTITUDE")
    start = c.local_position()
    echo_after(c, stream, lambda: c.position_target(P_IGN | A_IGN | YAW_IGN | RATE_IGN,
                                                    (0, 0, 0), (0.5, 0.0, 0.0), frame=8),
               P_IGN | A_IGN | YAW_IGN | RATE_IGN)
    t0 = c.latest("LOCAL_POSITION_NED").time_boot_ms  # 3 s of sim time at 0.5 m/s
    assert c.wait(lambda m: m.time_boot_ms - t0 >= 3000, 20.0, "LOCAL_POSITION_NED")
    end = c.local_position()
    assert end[1] - start[1] > 0.8 and abs(end[0] - start[0]) < 0.2, (start, end)
    echo_after(c, stream, at_hover, 3576, 3.0)

    # invalid set-points: refused, counted, never applied
    before = c.latest("POSITION_TARGET_LOCAL_NED")  # the hover stream goes on meanwhile
    bad = [
        dict(mask=4095 & ~512),  # nothing set
        dict(mask=3576, p=(NAN, 0.5, -1.5)),  # NaN in a field that is not ignored
        dict(mask=3576, p=(math.inf, 0.5, -1.5)),
        dict(mask=3576, p=(1e9, 0.5, -1.5)),  # out of range
        dict(mask=3576 | 512),  # force set-points
        dict(mask=3576, frame=7),  # LOCAL_OFFSET_NED
        dict(mask=3576, frame=8),  # BODY_NED position
    ]
    for b in bad:
        for _ in range(3):
            c.position_target(b["mask"], b.get("p", (0.5, 0.5, -1.5)), frame=b.get("frame", 1))
    m, _ = TimeTracker(c).until(lambda m: "Set-point refused" in statustext(m), 5.0)
    assert m is not None
    after = c.latest("POSITION_TARGET_LOCAL_NED")
    assert (after.x, after.y, after.z) == pytest.approx((before.x, before.y, before.z))

    # attitude + thrust (quaternion, hover thrust) and body rates
    hover_thr = 0.40  # antx MPC_THR_HOVER
    q = (math.cos(0.05), math.sin(0.05), 0.0, 0.0)  # roll 0.1 rad
    stream.fn = lambda: c.mav.set_attitude_target_send(0, c.sysid, 1, 0b111, q, 0, 0, 0,
                                                       hover_thr)
    assert c.wait(lambda m: abs(m.thrust - hover_thr) < 1e-6 and abs(m.q[1] - q[1]) < 1e-6,
                  3.0, "ATTITUDE_TARGET")
    assert c.wait(lambda m: abs(m.roll - 0.1) < 0.03, 3.0, "ATTITUDE")
    stream.fn = lambda: c.mav.set_attitude_target_send(0, c.sysid, 1, 0b10000000,
                                                       (1, 0, 0, 0), 0.0, 0.0, 0.3, hover_thr)
    assert c.wait(lambda m: abs(m.body_yaw_rate - 0.3) < 0.05, 3.0, "ATTITUDE_TARGET")
    echo_after(c, stream, at_hover, 3576, 3.0)
    assert c.custom_mode() == OFFBOARD  # the stream never lapsed
    stream.stop()
    ack = c.command(21)  # NAV_LAND: always accepted
    assert ack.result == 0
    c.close()
    assert sim.alive()


@pytest.mark.timeout(120)
def test_mode_change_acks(fcu_sim):
    sim = fcu_sim(22, "--speed", "3", "--seed", "6", "--no-zenoh")
    c = Client(22, port=sim.ports.api)
    assert c.set_mode(6).result == 1  # OFFBOARD without a stream: TEMPORARILY_REJECTED
    assert c.set_mode(1).result == 1  # MANUAL without RC: TEMPORARILY_REJECTED
    assert c.set_mode(99).result == 2  # unknown mode: DENIED
    assert c.command(176, 0, 3, 0).result == 2  # no CUSTOM_MODE_ENABLED: DENIED
    assert c.command(31010).result == 3  # unknown command: UNSUPPORTED
    assert c.command(22, NAN, NAN, NAN, NAN, NAN, NAN, NAN).result == 1  # disarmed takeoff
    take_off(c, 1.5)
    assert c.command(400, 0).result == 1  # disarm in the air: TEMPORARILY_REJECTED
    assert c.set_mode(3).result == 1  # POSCTL without manual input: TEMPORARILY_REJECTED
    sticks = Streamer(lambda: c.mav.manual_control_send(c.sysid, 0, 0, 500, 0, 0))
    time.sleep(0.2)  # centred sticks
    assert c.set_mode(3).result == 0  # POSCTL with them
    assert c.wait(lambda m: m.custom_mode == 3 << 16, 5.0)
    assert c.set_mode(4, 3).result == 0  # Hold
    sticks.stop()
    home = c.recv("HOME_POSITION", 5.0)
    ack = c.command(192, -1, 1, 0, NAN, home.latitude * 1e-7 + 1e-5, home.longitude * 1e-7,
                    NAN)
    assert ack.result == 0  # DO_REPOSITION ~1.1 m north
    assert c.wait(lambda m: abs(m.x - 1.11) < 0.1, 15.0, "LOCAL_POSITION_NED")
    assert c.set_mode(4, 5).result == 0  # RTL
    assert c.wait(lambda m: m.custom_mode == (4 << 16) | (5 << 24), 5.0)
    assert c.set_mode(4, 6).result == 0  # Land
    assert c.wait(lambda m: m.custom_mode == (4 << 16) | (6 << 24), 5.0)
    hover = list(c.local_position())
    s = hold_stream(c, hover)
    time.sleep(0.3)
    assert c.set_mode(6).result == 0  # OFFBOARD with a stream: ACCEPTED
    assert c.wait(lambda m: m.custom_mode == OFFBOARD, 5.0)
    s.stop()
    assert c.command(400, 0, 21196).result == 0  # forced disarm: ACCEPTED
    assert c.wait(lambda m: not m.base_mode & 128, 5.0)
    c.close()


@pytest.mark.timeout(120)
def test_offboard_loss_holds_then_lands_at_px4_timings(fcu_sim):
    sim = fcu_sim(23, "--speed", "3", "--seed", "7", "--no-zenoh")
    c = Client(23, port=sim.ports.api)
    take_off(c, 2.0)
    hover = list(c.local_position())
    s = hold_stream(c, hover)
    time.sleep(0.3)
    assert c.set_mode(6).result == 0
    s.stop()
    tt = TimeTracker(c)
    c.position_target(3576, tuple(hover))  # the last set-point ...
    t_stop = sim_time_of_arrival(c)  # ... and the sim time at which it arrived
    m, t_hold = tt.until(lambda m: "offboard set-points lost" in statustext(m), 10.0)
    assert m is not None
    m, t_land = tt.until(lambda m: "Failsafe: landing" in statustext(m), 15.0)
    assert m is not None
    # COM_OF_LOSS_T = 1 s after the last set-point; COM_FAIL_ACT_T = 5 s of hold, no RC
    # loss declared on the first 100 Hz position-loop tick after COM_OF_LOSS_T; t_hold is
    # the newest ATTITUDE time before the STATUSTEXT (10 ms resolution, may be earlier)
    assert 0.985 <= t_hold - t_stop < 1.05, (t_stop, t_hold)
    assert t_land - t_hold == pytest.approx(5.0, abs=0.05)
    hb = c.heartbeat()
    assert hb.custom_mode == (4 << 16) | (6 << 24) and hb.system_status == 5  # CRITICAL
    assert c.wait(lambda m: not m.base_mode & 128, 30.0)  # lands and disarms
    c.close()


@pytest.mark.timeout(120)
def test_geofence_breach_holds_then_lands(fcu_sim):
    sim = fcu_sim(24, "--speed", "3", "--seed", "8", "--no-zenoh", "--arena", "4x4x3")
    c = Client(24, port=sim.ports.api)
    take_off(c, 1.5)
    target = list(c.local_position())
    s = hold_stream(c, target)
    time.sleep(0.3)
    assert c.set_mode(6).result == 0
    target[0] = 3.0  # the fence is at x = 2 m
    tt = TimeTracker(c)
    m, t_breach = tt.until(lambda m: "Geofence breached" in statustext(m), 15.0)
    assert m is not None
    assert c.wait(lambda m: m.custom_mode == HOLD, 3.0)
    # while outside, OFFBOARD is refused even with the stream alive
    assert c.set_mode(6).result == 1
    m, t_land = tt.until(lambda m: "Failsafe: landing" in statustext(m), 15.0)
    assert t_land - t_breach == pytest.approx(5.0, abs=0.05)  # COM_FAIL_ACT_T of hold
    s.stop()
    assert c.wait(lambda m: not m.base_mode & 128, 30.0)
    assert "Failsafe: geofence, holding then landing" in sim.log()
    c.close()

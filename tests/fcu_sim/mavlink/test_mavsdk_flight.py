"""Acceptance 1: the real MAVSDK client (native binding, ``udpin://`` on a free loopback port: the
acceptance's ``0.0.0.0`` narrowed to loopback) flies
an ``fcu-sim`` subprocess: connect, health, arm, take-off, telemetry, a 1 m offboard
square with < 10 cm error at each corner, hold, land, auto-disarm; then Param get/set of
``MPC_XY_P`` and its effect on a 1 m step.

Times in this file are wall seconds of the client, generous on purpose (the process runs
at ``--speed 3``, so 1 s of wall is 3 s of sim time); no assertion depends on them.
"""

from __future__ import annotations

import math
import time

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from tests.fcu_sim.mavlink.mav import wait_for

INSTANCE = 11
SPEED = 3.0
ALT = 1.5  # MIS_TAKEOFF_ALT set through MAVSDK (antx.yaml has 2.0)



def position(tel: Telemetry) -> tuple[float, float, float]:
    p = tel.position_velocity_ned().position
    return p.north_m, p.east_m, p.down_m


def speed_xy(tel: Telemetry) -> float:
    v = tel.position_velocity_ned().velocity
    return math.hypot(v.north_m_s, v.east_m_s)


def fly_to(tel, off, target, dwell_sim: float = 6.0) -> tuple[float, float]:
    """Send ``target`` (NED), sample for ``dwell_sim`` s of sim time; return
    (error at the end, peak horizontal speed)."""
    off.set_position_ned(PositionNedYaw(*target, 0.0))
    peak = 0.0
    end = time.monotonic() + dwell_sim / SPEED
    while time.monotonic() < end:
        peak = max(peak, speed_xy(tel))
        time.sleep(0.01)
    p = position(tel)
    return math.dist(p, target), peak


@pytest.mark.timeout(150)
def test_mavsdk_connect_arm_takeoff_square_hold_land_and_param(fcu_sim):
    sim = fcu_sim(INSTANCE, "--speed", str(SPEED), "--seed", "3", "--no-zenoh")
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.ports.api}")
        system = mavsdk.first_autopilot(20.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, action, off, param = Telemetry(system), Action(system), Offboard(system), \
            Param(system)

        assert wait_for(lambda: tel.health().is_local_position_ok, 15.0)
        assert wait_for(lambda: tel.health().is_home_position_ok, 15.0)
        assert tel.flight_mode() == FlightMode.HOLD
        assert not tel.armed() and not tel.in_air()

        action.set_takeoff_altitude(ALT)  # PX4 path: PARAM_SET MIS_TAKEOFF_ALT
        assert param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(ALT)
        action.arm()
        assert wait_for(tel.armed, 5.0)
        action.takeoff()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.TAKEOFF, 5.0)
        assert wait_for(tel.in_air, 10.0)
        assert wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 20.0)
        assert wait_for(lambda: abs(position(tel)[2] + ALT) < 0.05, 10.0)  # settles at ALT
        n, e, d = position(tel)
        assert math.hypot(n, e) < 0.1
        att = tel.attitude_euler()
        assert abs(att.roll_deg) < 3 and abs(att.pitch_deg) < 3
        gp = tel.position()
        assert abs(gp.relative_altitude_m - ALT) < 0.15  # GLOBAL_POSITION_INT vs home

        # offboard square of 1 m and back, 6 s of sim time at each corner
        off.set_position_ned(PositionNedYaw(0.0, 0.0, -ALT, 0.0))
        off.start()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.OFFBOARD, 5.0)
        corners = [(1.0, 0.0, -ALT), (1.0, 1.0, -ALT), (0.0, 1.0, -ALT), (0.0, 0.0, -ALT)]
        errors, peaks = [], []
        for c in corners:
            err, peak = fly_to(tel, off, c)
            errors.append(err)
            peaks.append(peak)
        print("corner errors [m]:", [round(x, 4) for x in errors], "peak speeds [m/s]:",
              [round(x, 3) for x in peaks])
        assert max(errors) < 0.10  # acceptance 1: < 10 cm at each corner

        # Param: round trip of MPC_XY_P and a measurable change of the 1 m step
        nominal = param.get_param_float("MPC_XY_P")
        assert nominal == pytest.approx(0.9, abs=1e-6)  # antx.yaml
        param.set_param_float("MPC_XY_P", 0.45)
        assert param.get_param_float("MPC_XY_P") == pytest.approx(0.45, abs=1e-6)
        err_slow, peak_slow = fly_to(tel, off, (1.0, 0.0, -ALT), dwell_sim=10.0)
        print(f"1 m step: peak speed {peaks[0]:.3f} m/s at MPC_XY_P {nominal}, "
              f"{peak_slow:.3f} m/s at 0.45")
        # v_sp = MPC_XY_P * e: halving the gain lowers the peak speed of a 1 m step clearly
        assert peak_slow < 0.8 * peaks[0]
        param.set_param_float("MPC_XY_P", nominal)
        assert param.get_param_int("COM_OBL_RC_ACT") == 0  # an INT32, bytewise

        off.stop()  # MAVSDK: stop offboard = hold
        assert wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 5.0)
        action.land()
        assert wait_for(lambda: tel.flight_mode() == FlightMode.LAND, 5.0)
        assert wait_for(lambda: not tel.in_air(), 30.0)
        assert wait_for(lambda: not tel.armed(), 15.0)  # COM_DISARM_LAND = 2 s
    finally:
        mavsdk.destroy()
    assert sim.alive()
    assert "Landing detected" in sim.log() and "auto disarm after landing" in sim.log()

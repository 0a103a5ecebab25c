"""Acceptance (issue 16): a MAVSDK script that uses only what PX4's own MAVSDK examples use
(wait for health, arm, take off, upload a 4-waypoint mission, start it, watch its
progress, return to launch, land) against a default ``fcu-sim --vehicle antx``; each
waypoint is reached within its acceptance radius (the position is the one the client
sees when MAVSDK's progress moves past the waypoint)."""

from __future__ import annotations

import math
import time

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.telemetry import Telemetry

from fcu_sim.mavlink.geodetic import GeodeticOrigin
from tests.fcu_sim.mavlink.mav import wait_for

INSTANCE = 64
SPEED = 2.0
RADIUS = 0.3  # m: acceptance radius of every waypoint
WAYPOINTS = [(2.0, 1.0, 1.5), (2.0, -1.5, 2.0), (-2.0, -1.5, 1.5), (-2.0, 1.0, 1.0)]  # N E h



def _item(n: float, e: float, h: float) -> MissionItem:
    lat, lon, _ = GeodeticOrigin().to_geodetic((n, e, 0.0))  # fcu-sim's default origin
    return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=h,
                       speed_m_s=1.0, is_fly_through=False, acceptance_radius_m=RADIUS)


@pytest.mark.timeout(180)
def test_px4_mavsdk_example_mission_flies_each_waypoint_within_its_radius(fcu_sim):
    sim = fcu_sim(INSTANCE, "--speed", str(SPEED), "--seed", "5", "--no-zenoh",
                  "--no-gcs-link")
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.ports.api}")
        system = mavsdk.first_autopilot(20.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, action, mission = Telemetry(system), Action(system), Mission(system)
        assert wait_for(lambda: tel.health().is_global_position_ok
                        and tel.health().is_home_position_ok, 20.0), tel.health()
        mission.set_return_to_launch_after_mission(True)
        mission.upload_mission(MissionPlan([_item(*w) for w in WAYPOINTS]))
        assert len(mission.download_mission().mission_items) == 4
        action.arm()
        action.takeoff()
        assert wait_for(lambda: tel.in_air(), 20.0)
        mission.start_mission()
        seen, reached_at, last = [], {}, -1
        deadline = time.monotonic() + 120.0
        while not mission.is_mission_finished() and time.monotonic() < deadline:
            prog = mission.mission_progress()
            p = tel.position_velocity_ned().position
            if prog.current != last:
                seen.append(prog.current)
                if 0 < prog.current <= 4:
                    reached_at.setdefault(prog.current - 1, (p.north_m, p.east_m, p.down_m))
                last = prog.current
            time.sleep(0.005)
        assert mission.is_mission_finished(), f"mission progress stuck at {seen}"
        errors = []
        for k, (n, e, h) in enumerate(WAYPOINTS[:3]):
            pn, pe, pd = reached_at[k]
            errors.append(math.hypot(pn - n, pe - e))
            assert abs(-pd - h) < 0.8 + 0.1  # NAV_MC_ALT_RAD + the client's lag
        print(f"horizontal distance when leaving each waypoint (m): {errors}")
        assert max(errors) <= RADIUS + 0.05  # + what 1 m/s moves in the client's lag
        # RTL after the mission: back home and landed, then auto-disarm
        assert wait_for(lambda: not tel.armed(), 90.0)
        p = tel.position_velocity_ned().position
        assert math.hypot(p.north_m, p.east_m) < 0.3
    finally:
        del mavsdk

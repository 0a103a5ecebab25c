"""A real MAVSDK client against ``fcu-sim --vehicle antx`` (external vision, the arena's
geodetic origin): the health flags PX4's own MAVSDK examples wait for turn True, the
global origin is readable, and the heartbeat interval cannot be turned off."""

from __future__ import annotations

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.telemetry import Telemetry

from tests.fcu_sim.mavlink.mav import Client, wait_for

INSTANCE = 62



@pytest.mark.timeout(90)
def test_mavsdk_examples_health_gate_opens_and_origin_is_the_arena(fcu_sim):
    sim = fcu_sim(INSTANCE, "--speed", "2", "--no-zenoh", "--no-gcs-link")
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.ports.api}")
        system = mavsdk.first_autopilot(20.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel = Telemetry(system)
        # the loop of PX4's MAVSDK examples ("Waiting for drone to have a global position")
        assert wait_for(lambda: tel.health().is_global_position_ok
                        and tel.health().is_home_position_ok, 20.0), tel.health()
        origin = tel.get_gps_global_origin()
        assert (origin.latitude_deg, origin.longitude_deg) == pytest.approx((45.5, 9.23),
                                                                            abs=1e-7)
        assert origin.altitude_m == pytest.approx(130.0, abs=1e-3)
        home = tel.home()
        assert home.latitude_deg == pytest.approx(45.5, abs=1e-5)
    finally:
        del mavsdk


@pytest.mark.timeout(60)
def test_heartbeat_keeps_coming_after_a_request_to_stop_it(fcu_sim):
    sim = fcu_sim(INSTANCE + 1, "--speed", "2", "--no-zenoh", "--no-gcs-link")
    c = Client(INSTANCE + 1, port=sim.ports.api)
    try:
        ack = c.command(511, 0, -1)  # SET_MESSAGE_INTERVAL HEARTBEAT off
        assert ack is not None and ack.result == 4  # MAV_RESULT_FAILED, as PX4
        start = c.recv("SYSTEM_TIME")
        assert start is not None
        hbs = 0
        deadline_ms = start.time_boot_ms + 3000  # 3 s of sim time
        while True:
            m = c.recv(["HEARTBEAT", "SYSTEM_TIME"], timeout=5.0)
            assert m is not None
            if m.get_type() == "HEARTBEAT":
                hbs += 1
            elif m.time_boot_ms >= deadline_ms:
                break
        assert 2 <= hbs <= 4  # 1 Hz of sim time
    finally:
        c.close()

"""Acceptance (issue 16): MAVProxy ``wp load`` of a QGC WPL 110 file, then the mission is
flown in AUTO.MISSION (MAVProxy's PX4 name is MISSION; ``mode AUTO`` is ArduPilot's), and
``fence load`` uploads a fence; a pymavlink client on the API link watches the
MISSION_ITEM_REACHED the vehicle sends on every link."""

from __future__ import annotations

import time

import pytest

from fcu_sim.mavlink.geodetic import GeodeticOrigin
from tests.fcu_sim.mavlink.mav import Client
from tests.fcu_sim.mavlink.test_mavproxy import mavproxy, wait_line

pytest.importorskip("MAVProxy")

INSTANCE = 68
WAYPOINTS = [(0.0, 0.0, 1.5), (2.0, 1.0, 1.5), (2.0, -1.0, 2.0), (-1.0, 0.0, 1.5)]  # N E h


def _wpl(points, command=16, frame=3) -> str:
    o = GeodeticOrigin()
    lines = ["QGC WPL 110"]
    for k, (n, e, h) in enumerate(points):
        lat, lon, _ = o.to_geodetic((n, e, 0.0))
        lines.append("\t".join(map(str, [k, int(k == 0), frame, command, 0, 0.3, 0, 0,
                                         f"{lat:.8f}", f"{lon:.8f}", h, 1])))
    return "\n".join(lines) + "\n"


@pytest.mark.timeout(150)
def test_mavproxy_wp_load_mode_mission_flies_it_and_fence_load(fcu_sim, tmp_path):
    # speed 1: MAVProxy under load took 4.8 s of wall for 4 items, and the mission
    # protocol times out after 5 s of sim time (PX4 SITL too), i.e. 2.5 s at speed 2
    sim = fcu_sim(INSTANCE, "--no-zenoh", "--speed", "1")
    (tmp_path / "mission.txt").write_text(_wpl(WAYPOINTS))
    fence = [(-5.0, -2.5, 0.0), (5.0, -2.5, 0.0), (5.0, 2.5, 0.0), (-5.0, 2.5, 0.0)]
    (tmp_path / "fence.txt").write_text(_wpl(fence, command=5001, frame=0).replace(
        "\t0\t0.3\t0\t0\t", "\t4\t0\t0\t0\t"))  # param1: the polygon's vertex count
    with mavproxy(sim.ports.gcs, tmp_path) as (proc, q, seen):
        _fly_mission(proc, q, seen, Client(INSTANCE, port=sim.ports.api))


def _fly_mission(proc, q, seen: list, api: Client) -> None:
    def say(cmd: str) -> None:
        proc.stdin.write(cmd + "\n")
        proc.stdin.flush()

    try:
        assert wait_line(q, "Mode LOITER", 30, seen), "".join(seen)
        say("wp load mission.txt")
        assert wait_line(q, "Loaded 4 waypoint", 20, seen), "".join(seen)
        assert wait_line(q, "Sent all 4 waypoints", 20, seen), "".join(seen)
        assert wait_line(q, "MISSION_ACK: TYPE_MISSION: ACCEPTED", 20, seen), "".join(seen)
        say("fence load fence.txt")
        assert wait_line(q, "Loaded 4", 20, seen), "".join(seen)
        assert wait_line(q, "MISSION_ACK: TYPE_FENCE: ACCEPTED", 20, seen), "".join(seen)
        say("arm throttle")
        assert api.wait(lambda m: m.base_mode & 128, 10.0), "".join(seen)
        # MAVProxy 1.8.x's ``mode MISSION`` fails against PX4 before sending anything
        # ("required argument is not a float": cmd_mode hands pymavlink's px4_map tuple to
        # set_mode_px4), so the mode is set with the command MAVProxy would have sent
        say("long DO_SET_MODE 1 4 4")  # CUSTOM_MODE_ENABLED, AUTO, MISSION
        assert wait_line(q, "Mode MISSION", 10, seen), "".join(seen)
        reached = []
        deadline = time.monotonic() + 60.0
        while len(reached) < 4 and time.monotonic() < deadline:
            m = api.recv("MISSION_ITEM_REACHED", 1.0)
            if m is not None:
                reached.append(m.seq)
            while not q.empty():
                seen.append(q.get())
        assert reached == [0, 1, 2, 3], "".join(seen)
        print("".join(seen))
    finally:
        api.close()

"""An uploaded fence holds (issue 16), judged on the world truth: a pymavlink client
uploads a fence over the mission protocol (type 1: an inclusion pentagon smaller than the
arena, north edge at 4 m and a slanted south-west edge, and an exclusion circle) and rally
points (type 2) to a real ``fcu-sim`` over UDP, then sends what a careless client sends.
DO_REPOSITION outside (1.5 m and 10 m past the edge, into the exclusion circle, lat = 1e30)
is DENIED with PX4's STATUSTEXT; an offboard target 3.5 m past the edge and 1 m/s offboard
velocities across two edges are braked by the predictive check (``GF_PREDICT``). The worst
true excursion past the uploaded fence (from ``learnfly/world/<name>/truth`` on Zenoh)
must stay within 0.3 m; RTL returns to the closest rally point and lands there."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from fcu_sim.fence_zones import Zone, ZoneFence
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from learnfly import keys
from learnfly.payloads import decode
from tests.fcu_sim.mavlink.mav import (
    NAN,
    OFFBOARD,
    Client,
    Streamer,
    statustext,
    take_off,
    wait_for,
)
from tests.ports import zenoh_endpoint

INSTANCES = (83, 84)
GOAL = 0.3  # m
PENTAGON = ((4.0, -2.0), (4.0, 2.0), (0.0, 2.5), (-3.0, 0.0), (0.0, -2.5))  # N, E
CIRCLE = ((-1.5, 1.5), 0.5)  # exclusion: centre N, E and radius
RALLY = ((2.5, -1.0), (-2.0, 0.0))  # N, E
FENCE = ZoneFence((Zone(True, PENTAGON), Zone(False, center=CIRCLE[0], radius=CIRCLE[1])))
ORIGIN = GeodeticOrigin()
VEL_MASK = 0b110111000111  # velocity only, yaw given


def _latlon(n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = ORIGIN.to_geodetic((n, e, 0.0))
    return round(lat * 1e7), round(lon * 1e7)


def upload(c: Client, items: list[tuple], mission_type: int, timeout: float = 10.0):
    """The mission protocol's upload, as a GCS: items are (command, param1, n, e)."""
    c.mav.mission_count_send(c.sysid, 1, len(items), mission_type)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = c.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 1.0)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            return m
        command, p1, n, e = items[m.seq]
        c.mav.mission_item_int_send(c.sysid, 1, m.seq, 0, command, 0, 1, p1, 0, 0, 0,
                                    *_latlon(n, e), 0.0, mission_type)
    return None


class Truth:
    """The worst excursion past FENCE of the true position, from the Zenoh truth."""

    def __init__(self, session, name: str):
        self.worst = 0.0
        self.position = np.zeros(3)
        self.count = 0
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(keys.truth_key(name), self._on)

    def _on(self, sample) -> None:
        _, f = decode(bytes(sample.payload))
        p = np.asarray(f["position"], dtype=float)
        with self._lock:
            self.position, self.count = p, self.count + 1
            self.worst = max(self.worst, FENCE.excursion(p))

    def reset(self) -> float:
        with self._lock:
            w, self.worst = self.worst, 0.0
        return w

    def close(self) -> None:
        self._sub.undeclare()


def _fenced_vehicle(fcu_sim, instance: int, name: str, endpoint: str):
    sim = fcu_sim(instance, "--speed", "2", "--name", name, "--no-gcs-link",
                  "--zenoh-connect", endpoint, "--param", "COM_FAIL_ACT_T=25")
    c = Client(instance, port=sim.ports.api)
    fence = [(5001, 5, n, e) for n, e in PENTAGON] + [(5004, CIRCLE[1], *CIRCLE[0])]
    ack = upload(c, fence, 1)
    assert ack is not None and ack.type == 0, ack
    ack = upload(c, [(5100, 0, n, e) for n, e in RALLY], 2)
    assert ack is not None and ack.type == 0, ack
    take_off(c, 2.0)
    return sim, c


def _reposition(c: Client, n: float, e: float, lat_override: float | None = None):
    if lat_override is None:
        lat, lon = _latlon(n, e)
        c.mav.command_int_send(c.sysid, 1, 0, 192, 0, 0, -1, 1, 0, NAN, lat, lon, NAN)
        return c.recv("COMMAND_ACK", 5.0, cond=lambda m: m.command == 192)
    return c.command(192, -1, 1, 0, NAN, lat_override, 0.0, NAN)


def _param(c: Client, name: str, value: float) -> None:
    c.mav.param_set_send(c.sysid, 1, name.encode(), value, 9)
    echo = c.recv("PARAM_VALUE", 5.0, cond=lambda m: m.param_id == name)
    assert echo is not None and echo.param_value == value


def _hold_until_still(c: Client, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = c.latest("LOCAL_POSITION_NED", 2.0)
        if m is not None and math.hypot(m.vx, m.vy) < 0.05:
            return
    raise AssertionError("the vehicle did not come to rest")


@pytest.mark.timeout(120)
def test_reposition_outside_an_uploaded_fence_is_refused_and_offboard_is_braked(fcu_sim):
    from learnfly.transport import open_session

    endpoint = zenoh_endpoint()
    session = open_session(listen=[endpoint])
    truth = Truth(session, "fenced")
    try:
        _, c = _fenced_vehicle(fcu_sim, INSTANCES[0], "fenced", endpoint)
        assert truth.count > 0 and truth.reset() == 0.0
        c.drain()
        for n, e, lat in ((5.5, 0.0, None), (14.0, 0.0, None), (*CIRCLE[0], None),
                          (0.0, 0.0, 1e30)):  # 1.5 m and 10 m out, excluded, lat = 1e30
            ack = _reposition(c, n, e, lat)
            assert ack is not None and ack.result == 2, (n, e, ack)  # DENIED
            text = c.recv("STATUSTEXT", 3.0, cond=lambda m: "Reposition" in statustext(m))
            assert statustext(text) == "Reposition is outside geofence", (n, e, lat)
        worst_reposition = truth.reset()
        _param(c, "GF_MAX_HOR_DIST", 2.0)  # PX4's distance limit from home, as well
        ack = _reposition(c, 3.0, 0.0)
        assert ack is not None and ack.result == 2, ack
        _param(c, "GF_MAX_HOR_DIST", 0.0)
        ack = _reposition(c, 3.0, 0.0)  # inside: flown
        assert ack is not None and ack.result == 0, ack
        _hold_until_still(c)
        mask = 0b110111111000
        stream = Streamer(lambda: c.position_target(mask, p=(7.5, 0.0, -2.0)))
        try:
            time.sleep(0.5)
            ack = c.set_mode(6)
            assert ack is not None and ack.result == 0, ack
            assert c.wait(lambda m: m.custom_mode != OFFBOARD, 20.0), "never braked"
            _hold_until_still(c)
        finally:
            stream.stop()
        worst_offboard = truth.reset()
        assert wait_for(lambda: FENCE.contains(truth.position), 10.0), truth.position
        p = truth.position
        print(f"uploaded fence: reposition worst {worst_reposition:.3f} m, offboard target "
              f"3.5 m out worst {worst_offboard:.3f} m, held at N {p[0]:.2f} E {p[1]:.2f}")
        assert worst_reposition == 0.0 and worst_offboard <= GOAL
    finally:
        truth.close()
        session.close()


@pytest.mark.timeout(150)
def test_one_m_s_across_two_uploaded_edges_and_rtl_to_the_closest_rally_point(fcu_sim):
    from learnfly.transport import open_session

    endpoint = zenoh_endpoint()
    session = open_session(listen=[endpoint])
    truth = Truth(session, "fenced2")
    worst = {}
    try:
        _, c = _fenced_vehicle(fcu_sim, INSTANCES[1], "fenced2", endpoint)
        out_sw = -np.array([2.5, 3.0]) / math.hypot(2.5, 3.0)  # the SW edge's outward normal
        for label, start, v in (("north edge", (2.5, 0.0), (1.0, 0.0)),
                                ("south-west edge", (-0.5, -0.5), tuple(out_sw))):
            ack = _reposition(c, *start)
            assert ack is not None and ack.result == 0, (label, ack)
            _hold_until_still(c)
            truth.reset()
            stream = Streamer(lambda v=v: c.position_target(VEL_MASK, v=(*v, 0.0)))
            try:
                time.sleep(0.5)
                ack = c.set_mode(6)
                assert ack is not None and ack.result == 0, (label, ack)
                assert c.wait(lambda m: m.custom_mode != OFFBOARD, 20.0), label
                _hold_until_still(c)
            finally:
                stream.stop()
            worst[label] = truth.reset()
            assert wait_for(lambda: FENCE.contains(truth.position), 10.0), label
        print("1 m/s across the uploaded fence, worst true excursion: "
              + ", ".join(f"{k} {w:.3f} m" for k, w in worst.items()))
        assert max(worst.values()) <= GOAL
        ack = c.command(20)  # RTL: the closest of home (0, 0) and the rally points
        assert ack is not None and ack.result == 0, ack
        assert c.wait(lambda m: not m.base_mode & 128, 60.0), "did not land and disarm"
        p = truth.position
        d = [math.hypot(p[0] - n, p[1] - e) for n, e in RALLY]
        print(f"RTL landed at N {p[0]:.2f} E {p[1]:.2f}: {min(d):.2f} m from the rally point")
        assert min(d) < 0.3 and math.hypot(p[0], p[1]) > 1.0
    finally:
        truth.close()
        session.close()

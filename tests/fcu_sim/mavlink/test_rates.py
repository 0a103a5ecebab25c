"""Default GCS-link rates of a real ``fcu-sim`` measured over 10 s of sim time, beside
PX4 SITL's table (``px4-rc.mavlink`` on top of NORMAL mode; ``fcu_sim.mavlink.streams``)."""

from __future__ import annotations

from collections import Counter

import pytest

from fcu_sim.mavlink.streams import DEFAULT_RATES
from tests.fcu_sim.mavlink.mav import Client

INSTANCE = 70
SPAN_MS = 10_000


@pytest.mark.timeout(60)
def test_gcs_link_rates_are_px4_sitl_s(fcu_sim):
    sim = fcu_sim(INSTANCE, "--no-zenoh", "--speed", "2")
    c = Client(INSTANCE, port=sim.ports.gcs)
    try:
        start = c.recv("SYSTEM_TIME", 5.0)
        counts: Counter[str] = Counter()
        while True:
            m = c.conn.recv_match(blocking=True, timeout=2.0)
            assert m is not None, "the GCS link went silent"
            if m.get_type() == "SYSTEM_TIME" and m.time_boot_ms - start.time_boot_ms >= SPAN_MS:
                break
            counts[m.get_type()] += 1
        rates = {name: counts[name] / (SPAN_MS / 1000) for name, _, _ in DEFAULT_RATES.values()}
        print("GCS link, Hz of sim time (measured / PX4 SITL):")
        for name, _, hz in DEFAULT_RATES.values():
            print(f"  {name:28s} {rates[name]:6.1f} / {hz:g}")
        for name, _, hz in DEFAULT_RATES.values():
            if hz >= 1.0:
                assert rates[name] == pytest.approx(hz, rel=0.06, abs=0.11), name
        assert rates["LOCAL_POSITION_NED"] >= 47  # SITL's 50 Hz (PX4 firmware's NORMAL: 1)
    finally:
        c.close()


def _rates(c: Client, span_ms: int) -> dict[str, float]:
    start = c.recv("SYSTEM_TIME", 5.0)
    counts: Counter[str] = Counter()
    while True:
        m = c.conn.recv_match(blocking=True, timeout=2.0)
        assert m is not None, "the link went silent"
        if m.get_type() == "SYSTEM_TIME" and m.time_boot_ms - start.time_boot_ms >= span_ms:
            break
        if m.get_type() != "TIMESYNC" or m.tc1 == 0:  # requests only, not our replies
            counts[m.get_type()] += 1
    return {k: v / (span_ms / 1000) for k, v in counts.items()}


API_STREAMS = {"HIGHRES_IMU": 50.0, "ODOMETRY": 30.0, "ALTITUDE": 10.0,
               "ESTIMATOR_STATUS": 1.0, "TIMESYNC": 10.0, "NAV_CONTROLLER_OUTPUT": 10.0}
REQUESTABLE = {36: "SERVO_OUTPUT_RAW", 65: "RC_CHANNELS", 141: "ALTITUDE",
               230: "ESTIMATOR_STATUS", 241: "VIBRATION", 62: "NAV_CONTROLLER_OUTPUT",
               105: "HIGHRES_IMU", 331: "ODOMETRY", 42: "MISSION_CURRENT"}


@pytest.mark.timeout(90)
def test_api_link_streams_and_every_new_stream_is_requestable(fcu_sim):
    sim = fcu_sim(INSTANCE + 1, "--no-zenoh", "--speed", "2")
    c = Client(INSTANCE + 1, port=sim.ports.api)
    g = Client(INSTANCE + 1, port=sim.ports.gcs)
    try:
        rates = _rates(c, 5_000)
        print("API link, Hz of sim time (measured / PX4 SITL ONBOARD):")
        for name, hz in API_STREAMS.items():
            print(f"  {name:24s} {rates.get(name, 0.0):6.1f} / {hz:g}")
            assert rates.get(name, 0.0) == pytest.approx(hz, rel=0.06, abs=0.21), name
        ts = c.recv("TIMESYNC", 2.0, cond=lambda m: m.tc1 == 0)
        assert ts is not None and ts.ts1 > 0  # autopilot-initiated: ts1 = its time, ns
        for msg_id, name in REQUESTABLE.items():
            ack = g.command(512, msg_id)  # REQUEST_MESSAGE
            assert ack is not None and ack.result == 0, name
            assert g.recv(name, 3.0) is not None, name
        ack = g.command(511, 105, 20_000)  # SET_MESSAGE_INTERVAL: HIGHRES_IMU at 50 Hz
        assert ack is not None and ack.result == 0
        ack = g.command(511, 36, -1)  # SERVO_OUTPUT_RAW off
        assert ack is not None and ack.result == 0
        g.drain()
        rates = _rates(g, 3_000)
        print(f"GCS link after SET_MESSAGE_INTERVAL: HIGHRES_IMU {rates.get('HIGHRES_IMU')}"
              f" Hz, SERVO_OUTPUT_RAW {rates.get('SERVO_OUTPUT_RAW', 0.0)} Hz")
        assert rates.get("HIGHRES_IMU", 0.0) == pytest.approx(50.0, rel=0.06)
        assert rates.get("SERVO_OUTPUT_RAW", 0.0) <= 0.34  # at most one queued before
    finally:
        c.close()
        g.close()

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

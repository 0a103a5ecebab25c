"""Free-running fcu-sim takes a VISION_POSITION_ESTIMATE at the next physics step after it
arrives, not at the next 4 ms I/O tick (issue 14 item 5).

A pymavlink client answers each ATTITUDE (stamped at an I/O tick, ``time_boot_ms``) with a
vision fix whose capture time is that stamp. Taken at I/O ticks only, every capture ->
fusion latency fcu-sim measures (sim time) would be a whole number of ticks: 4 ms at the
least, whatever the load. Taken at the next physics step (1 ms), the fastest answers are
fused 1-3 ms after the tick. Judged on fcu-sim's own statistic (its summary's minimum).
"""

from __future__ import annotations

import re

import pytest

from tests.fcu_sim.mavlink.mav import Client

INSTANCE = 27
TICK_MS = 4.0  # fcu-sim's I/O period


@pytest.mark.timeout(90)
def test_vision_fix_is_fused_at_the_next_physics_step(fcu_sim):
    sim = fcu_sim(INSTANCE, "--vision", "mavlink", "--no-zenoh")
    c = Client(INSTANCE, port=sim.ports.api)
    try:
        answered = 0
        for _ in range(400):  # ~4 s of sim time at 100 Hz
            m = c.recv("ATTITUDE", timeout=2.0)
            assert m is not None, "no ATTITUDE from fcu-sim"
            c.mav.vision_position_estimate_send(m.time_boot_ms * 1000, 0.0, 0.0, -0.1,
                                                0.0, 0.0, 0.0)
            answered += 1
    finally:
        c.close()
    assert sim.stop() == 0
    found = re.search(r"latency p50 ([0-9.]+) ms, p99 [0-9.]+ ms, max [0-9.]+ ms "
                      r"\((\d+) samples, sim time; min ([0-9.]+) ms\)", sim.log())
    assert found, sim.log()[-2000:]
    samples, fastest = int(found.group(2)), float(found.group(3))
    assert samples >= answered // 2, f"only {samples} of {answered} fixes fused"
    assert fastest < TICK_MS - 0.5, (
        f"the fastest fix was fused {fastest} ms after its capture: at I/O ticks only")

"""The client-side sim clock follows the stamps, never runs backwards, never runs away."""

import time

from learnfly.clock import SimClock


def test_clock_follows_stamps_and_stops_with_them():
    c = SimClock(speed=10.0, max_extrapolation=0.05)
    assert not c.started
    c.observe(1.0)
    t1 = c.now()
    assert 1.0 <= t1 <= 1.5
    time.sleep(0.1)  # no new stamps: at most 0.05 s wall x speed 10 of extrapolation
    assert c.now() <= 1.5 + 1e-9
    c.observe(0.5)  # an older stamp changes nothing
    assert c.now() >= t1
    c.observe(1.2)  # a newer stamp behind the extrapolation: time holds, never goes back
    assert c.now() >= t1
    c.observe(3.0)
    assert c.now() >= 3.0

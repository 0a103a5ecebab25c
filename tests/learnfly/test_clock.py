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


def test_window_refs_judge_the_past_by_the_newest_stamp_and_the_future_by_the_horizon(
        monkeypatch):
    """After a stall (no stamp for 6 s of wall time at speed 2) an honest late frame is
    accepted; a replayed old one and one beyond what the simulation can have reached are not."""
    import types

    from learnfly import clock as clock_mod
    from learnfly.intake import Drops
    from learnfly.messages import decode_json, encode_json, receive

    wall = [100.0]
    monkeypatch.setattr(clock_mod.time, "monotonic", lambda: wall[0])
    c = clock_mod.SimClock(speed=2.0)
    c.observe(10.0)
    wall[0] += 6.0
    assert c.window_refs() == (10.0, 22.0)

    def sample(t):
        return types.SimpleNamespace(key_expr="k", payload=types.SimpleNamespace(
            to_bytes=lambda: encode_json(t, {})))

    drops = Drops()
    log = __import__("logging").getLogger("test")
    assert receive(sample(12.0), decode_json, "x", log, now=c.window_refs, drops=drops)
    assert receive(sample(4.0), decode_json, "x", log, now=c.window_refs, drops=drops) is None
    assert receive(sample(23.5), decode_json, "x", log, now=c.window_refs, drops=drops) is None
    assert drops.snapshot() == {"k": {"past": 1, "future": 1}}
    # the capped clock (now(): at most 50 ms of extrapolation) would have called the honest
    # frame "from the future": 12.0 > 10.1 + 1 s
    assert c.now() < 11.0


def test_no_single_first_stamp_sets_the_clock(monkeypatch):
    """issue 15: one absurd first frame (t = 1e6 s) is outvoted by the honest stamps."""
    from learnfly import clock as clock_mod

    wall = [50.0]
    monkeypatch.setattr(clock_mod.time, "monotonic", lambda: wall[0])
    c = clock_mod.SimClock(speed=2.0, confirm=3)
    c.observe(1.0e6)
    assert not c.started
    for k in range(3):
        wall[0] += 0.01
        c.observe(10.0 + 0.02 * k)
    assert c.started and abs(c.now() - 10.04) < 1e-9
    c2 = clock_mod.SimClock(speed=1.0, confirm=3)
    for t in (5.0, 900.0, 5.01, 7000.0):
        wall[0] += 0.01
        c2.observe(t)
    assert not c2.started  # two honest stamps, two absurd ones: nothing agrees three times

"""learnfly.pose_guard: a second publisher, a forged sequence, a rewind or a jump is flagged
and blocks the body's frames until the stream is consistent again for `recover` s."""

import numpy as np

from learnfly.pose_guard import PoseGuard

A, B = ("a" * 32, 6), ("b" * 32, 3)


def _stream(g, t0, n, src=A, sn0=0, p=(0.0, 0.0, -2.0), dt=0.01):
    return [g.check(t0 + k * dt, p, True, src, sn0 + k)[0] for k in range(n)]


def test_consistent_stream_passes_after_its_first_recover_seconds():
    g = PoseGuard("antx", recover=0.5, warmup=0.5)
    ok = _stream(g, 1.0, 300)
    assert not any(ok[:50]) and all(ok[50:])
    assert g.flags == {} and not g.suspect


def test_one_absurd_first_frame_does_not_become_the_reference():
    g = PoseGuard("antx", recover=0.5, warmup=0.5)
    assert g.check(1.0e6, (5.0, 5.0, -2.0), True, A, 0) == (False, None)
    ok = _stream(g, 1.0, 200, sn0=1)
    assert not ok[0] and not any(ok[:50]) and all(ok[51:]) and g.flags == {"rewind": 1}


def test_second_publisher_blocks_until_consistent_again():
    g = PoseGuard("antx", recover=0.5)
    assert all(_stream(g, 1.0, 100))
    used, why = g.check(1.995, (1.0, 0.0, -2.0), True, B, 0)  # a foreign frame
    assert (used, why) == (False, "source") and g.suspect
    ok = _stream(g, 2.0, 100, sn0=100)  # the genuine stream goes on
    assert not any(ok[:49]) and all(ok[51:])  # blocked for 0.5 s of capture time
    assert g.flags == {"source": 1} and not g.suspect


def test_forged_id_sequence_and_jump():
    g = PoseGuard("antx")
    _stream(g, 1.0, 100)
    assert g.check(2.0, (0.0, 0.0, -2.0), True, A, 50) == (False, "sequence")
    g2 = PoseGuard("antx")
    _stream(g2, 1.0, 100)
    assert g2.check(2.0, (1.0, 0.0, -2.0), True, A, 100) == (False, "jump")  # 1 m in 10 ms
    assert g2.check(1.5, (0.0, 0.0, -2.0), True, A, 101) == (False, "rewind")
    # 15 m/s at 100 Hz is 0.15 m + 0.05 m per frame: a fast honest flight passes
    g3 = PoseGuard("antx")
    xs = np.arange(200) * 0.12
    assert all(g3.check(1.0 + k * 0.01, (x, 0.0, -2.0), True, A, k)[0] for k, x in enumerate(xs))


def test_restarted_source_is_adopted_after_silence():
    g = PoseGuard("antx", recover=0.5)
    _stream(g, 1.0, 100)
    assert g.check(3.0, (0.0, 0.0, -2.0), True, B, 0) == (False, "source")
    ok = _stream(g, 3.01, 100, src=B, sn0=1)
    assert not any(ok[:48]) and all(ok[52:]) and g.source == B


def test_lenient_guard_drops_only_the_flagged_frames():
    """The GCS's guard: the foreign frame is dropped, the honest ones around it are kept."""
    g = PoseGuard("antx", strict=False)
    assert all(_stream(g, 1.0, 100))
    assert g.check(1.995, (1.0, 0.0, -2.0), True, B, 0) == (False, "source")
    assert all(_stream(g, 2.0, 100, sn0=100))


def test_a_newcomer_with_a_future_stamp_is_not_adopted():
    """The silence of the source is judged on the receiver's time, not on the newcomer's
    stamp: a spoofer stamping 0.9 s ahead does not take the stream over."""
    g = PoseGuard("antx", recover=0.5)
    _stream(g, 1.0, 100)
    assert g.check(2.9, (1.0, 0.0, -2.0), True, B, 0, now=2.0) == (False, "source")
    assert g.source == A
    assert g.check(3.0, (0.0, 0.0, -2.0), True, B, 1, now=2.6) == (False, "source")
    assert g.source == B  # A silent for 0.6 s of receiver time: adopted, and flagged

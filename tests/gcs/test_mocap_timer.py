"""Free-running ``gcs mocap`` publishes a frame when its camera latency has elapsed, not at
the next truth sample (issue 14 item 5; :mod:`gcs.mocap_timer`)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from gcs.arena import load_arena
from gcs.mocap_timer import MIN_SAMPLES, TruthClock
from learnfly import keys
from learnfly import messages as msg
from learnfly.payloads import encode_truth
from learnfly.transport import open_session
from tests.ports import zenoh_endpoint

REPO = Path(__file__).resolve().parents[2]
TICK = 0.004  # s: fcu-sim's truth period


def test_truth_clock_is_a_lower_estimate_of_sim_time():
    c = TruthClock()
    rng = np.random.default_rng(3)
    assert c.now(0.0) is None and c.wall_at(1.0) is None
    for k in range(300):  # speed 2, each stamp 0-3 ms of wall late
        t = k * TICK
        c.observe(t, 100.0 + t / 2.0 + rng.uniform(0.0, 0.003))
        if k + 1 < MIN_SAMPLES:
            assert c.speed() is None
    c.observe(0.5, 200.0)  # an older stamp: ignored
    assert c.speed() == pytest.approx(2.0, rel=0.02)
    wall = 100.0 + 299 * TICK / 2.0 + 0.001
    true_now = 2.0 * (wall - 100.0)
    assert true_now - 0.01 < c.now(wall) <= true_now + 1e-3
    assert c.wall_at(c.now(wall)) == pytest.approx(wall, abs=1e-9)


@pytest.mark.timeout(60)
def test_frames_go_out_before_the_truth_that_used_to_release_them(tmp_path):
    """The test is fcu-sim: truth on the 4 ms grid, paced at speed 1. Each truth stamp is
    recorded as sent *before* it is put, so a frame released by a truth sample (the old
    rule: at the first stamp >= capture + latency) always sees that stamp as sent. Frames
    that arrive while the newest stamp sent is still short of capture + latency can only
    come from the timer: a fifth at least must (none can under the old rule; about 60 %
    do on a quiet machine), and none may come
    before the truth of its capture instant (no pose is invented)."""
    latency = load_arena("flyart").mocap.latency
    endpoint = zenoh_endpoint()
    log = open(tmp_path / "mocap.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "gcs.mocap_process", "--listen", endpoint,
                             "--vehicle", "antx"], cwd=REPO, stdout=log,
                            stderr=subprocess.STDOUT)
    session = None
    try:
        end = time.monotonic() + 30.0
        while session is None:
            try:
                session = open_session(connect=[endpoint])
            except Exception:
                if time.monotonic() > end or proc.poll() is not None:
                    raise
                time.sleep(0.1)
        sent = [-1.0]  # the newest truth stamp sent
        frames: list[tuple[float, float]] = []  # (capture time, newest truth sent)
        lock = threading.Lock()

        def on_pose(sample) -> None:
            m = msg.decode_mocap(bytes(sample.payload.to_bytes()))
            with lock:
                frames.append((m["capture_time"], sent[0]))

        sub = session.declare_subscriber(keys.mocap_key("antx"), on_pose)
        pub = session.declare_publisher(keys.truth_key("antx"))
        q, z = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3)
        wall0 = time.monotonic()
        for k in range(750):  # 3 s
            t = round(k * TICK, 6)
            time.sleep(max(0.0, wall0 + t - time.monotonic()))
            with lock:
                sent[0] = t
            pub.put(encode_truth(t, np.array([0.0, 0.0, -1.0]), q, z, z, False, False))
        time.sleep(0.05)
        sub.undeclare()
        with lock:
            got = list(frames)
        assert len(got) >= 150, f"only {len(got)} frames in 3 s (log: {log.name})"
        early = [tc for tc, s in got if s < tc + latency - 1e-9]
        assert all(s >= tc - 1e-9 for tc, s in got), "a frame before its truth"
        assert len(early) >= len(got) // 5, (
            f"{len(early)} of {len(got)} frames went out before the truth sample past "
            f"capture + {latency * 1e3:g} ms")
    finally:
        if session is not None:
            session.close()
        proc.terminate()
        proc.wait(10)
        log.close()

"""Free-running FCC: a mocap pose wakes the loop, which forwards it at once (issue 14 item 5).

Real parts: a Zenoh hub and publisher, the ``fcc`` process's own run loop
(:meth:`fcc.process.FccProcess.run`: Zenoh subscriber, real MAVSDK) and a pymavlink
autopilot that receives the VISION_POSITION_ESTIMATE. The loop's poll period is set to
2 s here, so a loop that only polled would forward at most one pose of a 0.6 s stream; the
wake-up forwards (nearly) every one. And the rate limit on capture times: two poses that
arrive together, 10 ms of capture time apart, both go out.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")

import fcc.process  # noqa: E402
from fcc.actions import VisionPose  # noqa: E402
from fcc.core import FccConfig, FccCore  # noqa: E402
from fcc.process import FccProcess, parse_args  # noqa: E402
from learnfly import keys  # noqa: E402
from learnfly import messages as msg  # noqa: E402
from learnfly.transport import open_session  # noqa: E402
from tests.ports import zenoh_endpoint  # noqa: E402

PERIOD = 0.01  # s of capture time between poses (the arena's 100 Hz)
POSES = 60
POLL = 2.0  # s: the loop's poll period in this test


@pytest.mark.timeout(90)
def test_pose_wakes_the_loop_and_is_forwarded(autopilot, monkeypatch):
    monkeypatch.setattr(fcc.process, "LOOP_PERIOD", POLL)
    endpoint = zenoh_endpoint()
    hub = open_session(listen=[endpoint])
    proc = FccProcess(parse_args(["--vehicle", "antx", "--zenoh-connect", endpoint, "--fcu",
                                  f"udpin://127.0.0.1:{autopilot.port_for_mavsdk}"]))
    runner = threading.Thread(target=proc.run, daemon=True)
    runner.start()
    pub = hub.declare_publisher(keys.mocap_key("antx"))
    k = 0
    seen: set[int] = set()

    def put() -> int:
        nonlocal k
        tc = round(10.0 + k * PERIOD, 6)
        pub.put(msg.encode_mocap(tc, [0.0, 0.0, -1.0 - 1e-4 * k], [1.0, 0.0, 0.0, 0.0]))
        k += 1
        return round(tc * 1e6)

    def receive(timeout: float) -> None:
        m = autopilot.recv_match(type="VISION_POSITION_ESTIMATE", blocking=True,
                                 timeout=timeout)
        if m is not None:
            seen.add(m.usec)

    try:
        end = time.monotonic() + 40.0  # a bound only: MAVSDK connecting, the clock starting
        while not seen and time.monotonic() < end:
            put()
            receive(PERIOD)
        assert seen, "the FCC never forwarded a pose"
        stream = []
        for _ in range(POSES):  # 0.6 s: under a 2 s poll, one loop pass at most
            stream.append(put())
            receive(PERIOD)
        end = time.monotonic() + 1.0
        while stream[-1] not in seen and time.monotonic() < end:
            receive(0.1)
        forwarded = sum(usec in seen for usec in stream)
        assert forwarded >= POSES // 2, (
            f"{forwarded} of {POSES} poses forwarded in 0.6 s with the loop's poll at "
            f"{POLL:g} s: the poses do not wake the loop")
    finally:
        proc.stop.set()
        proc.wake.set()
        runner.join(10.0)
        hub.close()
    assert not runner.is_alive()


@pytest.mark.parametrize("by_capture", [True, False])
def test_vision_rate_limit_on_capture_times(by_capture):
    core = FccCore(FccConfig("antx", "antx", vision_by_capture=by_capture))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    out = []
    t = 20.0  # both poses arrive at the same instant of the FCC's clock
    for tc in (19.99, 20.0):
        core.on_mocap(t, tc, np.array([0.0, 0.0, -1.0]), q)
        out += [a.capture_time for a in core.vision(t) if isinstance(a, VisionPose)]
    assert out == ([19.99, 20.0] if by_capture else [19.99])

"""FCC core under spoofed mocap (issue 15, item 3): a second publisher offset by 1 m for
1 s is flagged on the status, none of its frames nor of the honest stream's reach the FCU
meanwhile (it coasts), and forwarding resumes 0.2 s after the stream is consistent again."""

import numpy as np

from fcc import actions as act
from fcc.core import FccConfig, FccCore, FcuDigest

HUB, SPOOFER = ("a" * 32, 6), ("b" * 32, 1)
HOVER = np.array([0.0, 0.0, -2.0])
Q = np.array([1.0, 0, 0, 0])


def test_spoofed_stream_is_flagged_and_not_forwarded():
    core = FccCore(FccConfig("antx", "antx"))
    core.on_fcu(0.0, FcuDigest(armed=True, in_air=True, mode="OFFBOARD", position=HOVER))
    forwarded = []  # (t, position) of every VisionPose
    sn, t, dt = 0, 0.0, 0.01
    while t < 4.0 - 1e-9:
        core.on_mocap(t, t, HOVER, Q, True, HUB, sn)
        sn += 1
        if 1.0 <= t < 2.0:  # the spoofer, interleaved, 1 m off
            core.on_mocap(t, t + 0.005, HOVER + [1.0, 0, 0], Q, True, SPOOFER, 0)
        forwarded += [(t, a.position) for a in core.step(t) if isinstance(a, act.VisionPose)]
        if abs(t - 1.5) < dt / 2:
            mid = core.status()["pose_guard"]
        t += dt
    ts = np.array([x for x, _ in forwarded])
    ps = np.array([p for _, p in forwarded])
    st = core.status()["pose_guard"]
    print(f"forwarded {len(ts)} poses in 4 s; during the spoof "
          f"{int(np.sum((ts >= 1.0) & (ts < 2.0)))}, in the 0.2 s after it "
          f"{int(np.sum((ts >= 2.0) & (ts < 2.19)))}; flags {st['flags']}")
    assert mid["suspect"] and not st["suspect"]
    assert st["flags"]["source"] == 100  # every foreign frame, once each
    assert np.all(np.abs(ps - HOVER).max(axis=1) < 1e-9)  # no spoofed pose reached the FCU
    assert not np.any((ts >= 1.0) & (ts < 2.19))  # coasting through, and 0.2 s after
    assert np.sum(ts >= 2.21) > 175  # then forwarded again at 100 Hz
    ev = [e for e in core.events if "mocap" in e]
    assert len(ev) == 2 and "suspect (source)" in ev[0] and "consistent again" in ev[1]

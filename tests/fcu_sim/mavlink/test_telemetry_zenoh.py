"""FCU telemetry on Zenoh from a real ``fcu-sim``: ``learnfly/fcu/<name>/telemetry`` at
``--telemetry-hz`` (default 50) of sim time with exactly the documented fields, from the
session that publishes the truth; ``--telemetry-hz 0`` turns it off."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from learnfly import keys
from learnfly.messages import decode_json
from tests.fcu_sim.mavlink.mav import Client
from tests.fcu_sim.mavlink.test_process import run
from tests.ports import zenoh_endpoint

INSTANCES = (38, 39)
FIELDS = {"v", "t", "position", "velocity", "quaternion", "q_sp", "thrust_sp", "rates_sp",
          "mode", "armed", "landed", "landed_state", "pacing_slips", "fusion_latency_p99"}


@pytest.mark.timeout(60)
def test_telemetry_option_is_documented_and_checked():
    r = run("--help")
    assert r.returncode == 0 and "--telemetry-hz" in r.stdout
    r = run("--telemetry-hz", "300")
    assert r.returncode == 2 and "'300' must be 0 (off) or a rate in (0, 250] Hz" in r.stderr


def _collect(session, name: str):
    got: list[bytes] = []
    lock = threading.Lock()

    def cb(sample):
        with lock:
            got.append(bytes(sample.payload))

    return got, session.declare_subscriber(keys.telemetry_key(name), cb)


@pytest.mark.timeout(120)
def test_fcu_telemetry_at_50_hz_of_sim_time_with_the_documented_fields(fcu_sim):
    from learnfly.transport import open_session

    endpoint = zenoh_endpoint()
    session = open_session(listen=[endpoint])
    on, sub_on = _collect(session, "tele")
    off, sub_off = _collect(session, "quiet")
    truth: list[bytes] = []
    sub_truth = session.declare_subscriber(keys.truth_key("quiet"),
                                           lambda s: truth.append(bytes(s.payload)))
    try:
        sim = fcu_sim(INSTANCES[0], "--speed", "2", "--name", "tele", "--no-gcs-link",
                      "--zenoh-connect", endpoint)
        fcu_sim(INSTANCES[1], "--speed", "2", "--name", "quiet", "--no-gcs-link",
                "--telemetry-hz", "0", "--zenoh-connect", endpoint)
        c = Client(INSTANCES[0], port=sim.ports.api)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and len(on) < 100:
            time.sleep(0.1)
        home = c.recv("HOME_POSITION", 10.0)
        assert home is not None
        ack = c.command(400, 1)  # arm
        assert ack is not None and ack.result == 0, ack
        ack = c.command(22, *[float("nan")] * 6, home.altitude * 1e-3 + 1.0)  # take off
        assert ack is not None and ack.result == 0, ack
        # judged on the messages: wait (wall) until one says the vehicle left the ground
        while time.monotonic() < deadline and not any(
                decode_json(r)["landed_state"] == "IN_AIR" for r in on[-10:]):
            time.sleep(0.1)
        c.close()
    finally:
        for s in (sub_on, sub_off, sub_truth):
            s.undeclare()
        session.close()
    msgs = [decode_json(r) for r in on]
    assert len(msgs) > 100
    assert all(set(m) == FIELDS for m in msgs)
    t = np.array([m["t"] for m in msgs])
    # one message every 20 ms of sim time (50 Hz >= 30 Hz), none lost on loopback
    np.testing.assert_allclose(np.diff(t), 0.02, atol=1e-9)
    assert len(t) / (t[-1] - t[0] + 0.02) >= 30.0
    for m in msgs:
        assert len(m["position"]) == len(m["velocity"]) == 3 and len(m["quaternion"]) == 4
        assert isinstance(m["armed"], bool) and isinstance(m["landed"], bool)
        assert m["landed"] == (m["landed_state"] == "ON_GROUND")
        assert m["mode"] in ("AUTO_LOITER", "AUTO_TAKEOFF")
        idle = m["thrust_sp"] is None
        assert idle == (m["q_sp"] is None) == (m["rates_sp"] is None)
        if not idle:
            assert len(m["q_sp"]) == 4 and len(m["rates_sp"]) == 3
            assert 0.0 <= m["thrust_sp"] <= 1.0 and m["armed"]
    assert not msgs[0]["armed"] and msgs[0]["thrust_sp"] is None  # on the floor, disarmed
    flying = [m for m in msgs if m["landed_state"] == "IN_AIR"]
    assert flying and flying[-1]["armed"] and flying[-1]["position"][2] < -0.3
    assert off == [] and len(truth) > 100  # --telemetry-hz 0: the truth only

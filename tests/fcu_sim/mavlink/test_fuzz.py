"""Acceptance 3: a seeded, bounded fuzz test. 20,000+ hostile frames (see
:mod:`tests.fcu_sim.mavlink.fuzz`) hit the API link while the vehicle hovers in OFFBOARD on a
valid 20 Hz stream: the process stays alive, heartbeats continue (in OFFBOARD, armed), and
the true position (world truth over Zenoh, independent of the autopilot's estimate) stays
within 5 cm of the hover set-point throughout."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from learnfly import keys
from learnfly.payloads import decode
from learnfly.transport import open_session
from tests.fcu_sim.mavlink.fuzz import Fuzzer
from tests.fcu_sim.mavlink.mav import OFFBOARD, Client, hold_stream, take_off
from tests.ports import zenoh_endpoint

INSTANCE = 25
N_DATAGRAMS = 20_000  # each one a frame, a broken frame, noise, or several frames
SEED = 20261212


@pytest.mark.timeout(150)
def test_fuzz_while_hovering_in_offboard(fcu_sim):
    zenoh = zenoh_endpoint()
    session = open_session(listen=[zenoh])
    truth: list[tuple[float, np.ndarray]] = []
    lock = threading.Lock()

    def on_truth(sample):
        _, f = decode(bytes(sample.payload))
        with lock:
            truth.append((f["t"], np.array(f["position"])))

    sub = session.declare_subscriber(keys.truth_key(f"antx_{INSTANCE}"), on_truth)
    try:
        sim = fcu_sim(INSTANCE, "--speed", "2", "--seed", "9", "--zenoh-connect", zenoh)
        c = Client(INSTANCE, port=sim.ports.api)
        take_off(c, 2.0)
        hover = list(c.local_position())
        stream = hold_stream(c, hover)
        time.sleep(0.3)
        assert c.set_mode(6).result == 0
        time.sleep(1.5)  # settle on the offboard set-point
        with lock:
            truth.clear()

        fuzzer = Fuzzer(SEED, c.sysid)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = {"frames": 0, "datagrams": 0}

        def fuzz():
            while sent["datagrams"] < N_DATAGRAMS:
                for _ in range(50):
                    _, data, n = fuzzer.datagram()
                    sock.sendto(data, ("127.0.0.1", sim.ports.api_bind))
                    sent["frames"] += n
                    sent["datagrams"] += 1
                time.sleep(0.005)

        th = threading.Thread(target=fuzz, daemon=True)
        th.start()
        heartbeats = []
        while th.is_alive():
            m = c.recv("HEARTBEAT", 0.5)
            if m is not None:
                heartbeats.append(m)
        th.join()
        end = time.monotonic() + 1.0  # and a little after the storm
        while time.monotonic() < end:
            m = c.recv("HEARTBEAT", 0.5)
            if m is not None:
                heartbeats.append(m)
        stream.stop()
        sock.close()
        assert sim.alive()
        with lock:
            samples = list(truth)
        t = np.array([s[0] for s in samples])
        err = np.array([np.linalg.norm(s[1] - np.array(hover)) for s in samples])
        duration = t[-1] - t[0]
        print(f"fuzz: {sent['frames']} frames in {sent['datagrams']} datagrams "
              f"{fuzzer.counts}; {len(samples)} truth samples over {duration:.1f} s sim; "
              f"max hover error {100 * err.max():.2f} cm; {len(heartbeats)} heartbeats")
        assert sent["datagrams"] >= N_DATAGRAMS
        assert duration > 2.0 and len(samples) > 240 * duration * 0.95  # truth ≥ 240 Hz
        assert err.max() < 0.05  # acceptance 3: < 5 cm throughout
        assert len(heartbeats) >= int(duration) - 1  # 1 Hz of sim time, never stopped
        assert all(h.custom_mode == OFFBOARD and h.base_mode & 128 for h in heartbeats)
        assert c.command(21).result == 0  # still answers commands
        c.close()
    finally:
        sub.undeclare()
        session.close()
    assert sim.stop() == 0
    log = sim.log()
    assert "bad_frames" in log and "Set-point refused" in log and "keeps_up" in log
    import re

    frames = int(re.search(r"api link \{[^}]*'frames': (\d+)", log).group(1))
    assert frames >= 20_000  # complete frames that reached the decoder (plus noise)

"""The ``fcu-sim`` process: --help, errors on bad arguments and busy ports, clean
SIGTERM shutdown, instances side by side, world truth on Zenoh at 250 Hz of sim time."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from learnfly import keys
from learnfly.payloads import TRUTH, decode
from learnfly.transport import open_session
from tests.fcu_sim.mavlink.conftest import REPO
from tests.fcu_sim.mavlink.mav import Client
from tests.ports import ArenaPorts, free_port, zenoh_endpoint


def run(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fcu_sim", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.timeout(60)
def test_help_documents_every_option():
    r = run("--help")
    assert r.returncode == 0
    for opt in ("--vehicle", "--instance", "--speed", "--seed", "--signing-key", "--gcs-port",
                "--api-port", "--zenoh-connect", "--zenoh-listen", "--no-zenoh", "--arena",
                "--origin", "--param", "--vision", "--duration", "--sysid"):
        assert opt in r.stdout, opt


@pytest.mark.timeout(60)
@pytest.mark.parametrize("args, message", [
    (("--speed", "0"), "must be a positive number"),
    (("--instance", "500"), "must be in 0-99"),
    (("--arena", "12x6"), "expected LxWxH"),
    (("--param", "MPC_XY_P"), "expected NAME=VALUE"),
    (("--bogus",), "unrecognized arguments"),
])
def test_bad_arguments_exit_2_with_a_message(args, message):
    r = run(*args)
    assert r.returncode == 2 and message in r.stderr, r.stderr


@pytest.mark.timeout(60)
@pytest.mark.parametrize("args, message", [
    (("--vehicle", "nope", "--no-zenoh"), "unknown vehicle 'nope'"),
    (("--param", "MPC_XY_P=7", "--no-zenoh"), "MPC_XY_P = 7, must be in [0, 2]"),
    (("--signing-key", "/nonexistent/key", "--no-zenoh"), "cannot read the signing key"),
    (("--zenoh-connect", "tcp/0.0.0.0:7447"), "wildcard addresses are not allowed"),
])
def test_config_errors_exit_1_with_a_message(args, message):
    r = run("--instance", "32", *ArenaPorts.probe().fcu_args(), *args)
    assert r.returncode == 1 and message in r.stderr, r.stderr


@pytest.mark.timeout(60)
def test_busy_port_exits_1_and_says_which():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy = free_port()
    blocker.bind(("127.0.0.1", busy))
    try:
        r = run("--instance", "33", "--no-zenoh", *ArenaPorts.probe().fcu_args(),
                "--api-bind-port", str(busy))
    finally:
        blocker.close()
    assert r.returncode == 1
    assert f"UDP port {busy} on 127.0.0.1 is busy" in r.stderr, r.stderr


@pytest.mark.timeout(60)
def test_sigterm_shuts_down_cleanly_with_a_summary(fcu_sim):
    sim = fcu_sim(34, "--no-zenoh", "--speed", "2")
    time.sleep(0.5)
    sim.proc.send_signal(signal.SIGTERM)
    assert sim.proc.wait(10) == 0
    assert "signal SIGTERM: shutting down" in sim.log() and "summary: sim" in sim.log()


@pytest.mark.timeout(90)
def test_two_instances_side_by_side_and_truth_on_zenoh(fcu_sim):
    endpoint = zenoh_endpoint()
    session = open_session(listen=[endpoint])
    got: dict[str, list] = {"antx_35": [], "antx_36": []}
    lock = threading.Lock()

    def collector(name):
        def cb(sample):
            with lock:
                got[name].append(bytes(sample.payload))
        return cb

    subs = [session.declare_subscriber(keys.truth_key(n), collector(n)) for n in got]
    try:
        a = fcu_sim(35, "--speed", "2", "--zenoh-connect", endpoint)
        b = fcu_sim(36, "--speed", "2", "--zenoh-connect", endpoint)
        ca, cb = Client(35, port=a.ports.api), Client(36, port=b.ports.api)
        assert (ca.sysid, cb.sysid) == (36, 37)  # system id 1 + instance
        time.sleep(1.0)
        ca.close()
        cb.close()
    finally:
        for s in subs:
            s.undeclare()
        session.close()
    assert a.alive() and b.alive()
    for name, raws in got.items():
        assert len(raws) > 200, name
        fields = [decode(r) for r in raws]
        assert all(s is TRUTH for s, _ in fields)
        t = np.array([f["t"] for _, f in fields])
        # one sample every 4 ms of sim time: 250 Hz (>= 240 Hz), none lost on loopback
        np.testing.assert_allclose(np.diff(t), 0.004, atol=1e-9)
        pos = np.array([f["position"] for _, f in fields])
        assert np.all(np.abs(pos[:, :2]) < 0.01) and np.all(pos[:, 2] > -0.01)  # on the floor
        q = np.array([f["quaternion"] for _, f in fields])
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
        assert all(f["flags"] & 1 for _, f in fields)  # on the ground

"""``gcs mocap --source motioncapture:TYPE`` (issue 17, item 7): a real motion-capture
system through the ``motioncapture`` package publishes the emulator's Zenoh contract. The
package's own ``mock`` system (fixed rigid bodies at a fixed rate) stands in for the
cameras: a real ``gcs mocap`` process, a real Zenoh subscriber."""

from __future__ import annotations

import logging
import math
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from gcs.mocap_source import FRAMES, MocapSourceError, SourceOptions, to_arena
from learnfly import keys
from learnfly import messages as msg
from learnfly.geometry import euler_to_quat, quat_to_dcm
from learnfly.transport import open_session

REPO = Path(__file__).resolve().parents[2]
pytest.importorskip("motioncapture")


def test_frames_map_to_ned_and_frd_as_an_independent_computation_says():
    # ENU world, FLU body, identity attitude: the body's nose points east = NED yaw +90 deg
    p, q = to_arena([1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0], "enu")
    assert np.allclose(p, [2.0, 1.0, -3.0])
    assert np.allclose(q, euler_to_quat(0.0, 0.0, math.pi / 2))
    # NWU / FLU identity is NED / FRD identity; positions: north, -west, -up
    p, q = to_arena([1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0], "nwu")
    assert np.allclose(p, [1.0, -2.0, -3.0]) and np.allclose(q, [1.0, 0.0, 0.0, 0.0])
    # any attitude: the body's axes expressed in NED equal the converted axes
    rng = np.random.default_rng(3)
    for frame, (c_w, c_b) in FRAMES.items():
        for _ in range(20):
            q_src = rng.normal(size=4)
            q_src /= np.linalg.norm(q_src)
            _, q = to_arena(np.zeros(3), q_src, frame)
            R_src, R = quat_to_dcm(q_src), quat_to_dcm(q)
            for axis in np.eye(3):  # a body vector, in the source's body axes
                assert np.allclose(R @ (c_b @ axis), c_w @ (R_src @ axis))
            assert q[0] >= 0.0


@pytest.mark.parametrize(("source", "opts", "frame", "bodies", "what"), [
    ("vicon", [], "ned", [], "use 'emulator' or 'motioncapture:TYPE'"),
    ("motioncapture:", [], "ned", [], "use 'emulator'"),
    ("motioncapture:mock", ["hostname"], "ned", [], "expected KEY=VALUE"),
    ("motioncapture:mock", [], "xyz", [], "--source-frame 'xyz'"),
    ("motioncapture:mock", [], "ned", ["a=b/c"], "cannot be a Zenoh key segment"),
])
def test_bad_source_options_are_named(source, opts, frame, bodies, what):
    with pytest.raises(MocapSourceError, match=what.replace("(", r"\(").replace("*", r"\*")):
        SourceOptions.parse(source, opts, frame, bodies)


def _mocap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs.cli", "mocap", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(("args", "what"), [
    (["--source", "motioncapture:nosuch"], "Unknown motion capture type"),
    (["--source", "motioncapture:mock", "--lockstep"], "--lockstep needs the emulator"),
    (["--source", "optitrack"], "use 'emulator' or 'motioncapture:TYPE'"),
])
def test_gcs_mocap_refuses_a_bad_source_in_one_line(args, what):
    out = _mocap(*args)
    assert out.returncode == 2, out.stderr
    assert what in out.stderr and "Traceback" not in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.timeout(120)
def test_a_mock_system_publishes_arena_poses(arena_ports):
    zenoh_endpoint = arena_ports.endpoint
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "mocap", "--listen", zenoh_endpoint,
         "--source", "motioncapture:mock", "--source-frame", "enu",
         "--source-opt", "rigid_bodies=cf7(1,2,3,1,0,0,0);lost(nan,0,0,1,0,0,0)",
         "--source-opt", "frequency=100", "--source-body", "cf7=antx"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    got: list[dict] = []
    lock = threading.Lock()
    enough = threading.Event()

    def on_pose(sample) -> None:
        m = msg.receive(sample, msg.decode_mocap, "mocap", logging.getLogger("test"))
        with lock:
            got.append(m)
            if len(got) >= 30:
                enough.set()

    session = None
    try:
        end = time.monotonic() + 60.0
        while session is None and time.monotonic() < end and proc.poll() is None:
            try:
                session = open_session(connect=[zenoh_endpoint], wait=1.0)
            except Exception:  # noqa: BLE001 - the hub is not up yet
                time.sleep(0.2)
        assert session is not None, "the hub never came up"
        sub = session.declare_subscriber(keys.mocap_key("antx"), on_pose)
        lost = session.declare_subscriber(keys.mocap_key("lost"), lambda s: got.append(None))
        assert enough.wait(60.0), f"only {len(got)} poses"
        sub.undeclare()
        lost.undeclare()
    finally:
        if session is not None:
            session.close()
        proc.terminate()
        out = proc.communicate(timeout=20)[0]
    with lock:
        frames = list(got)
    assert None not in frames  # the untracked body is never published
    t = np.array([f["capture_time"] for f in frames])
    print(f"{len(frames)} poses of 'cf7' as antx; capture times {t[0]:.3f}..{t[-1]:.3f} s")
    assert np.all(np.diff(t) > 0) and t[0] >= 0
    for f in frames:
        assert np.allclose(f["position"], [2.0, 1.0, -3.0], atol=1e-6)  # ENU -> NED
        assert np.allclose(f["quaternion"], euler_to_quat(0.0, 0.0, math.pi / 2), atol=1e-6)
        assert f["valid"]
    assert "tracking 'cf7' as body 'antx'" in out and "Traceback" not in out

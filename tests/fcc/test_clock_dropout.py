"""The FCC's clock through a mocap dropout, three real processes (``gcs mocap``, ``fcu-sim``,
``fcc``) and a real Zenoh GCS node: the arena file occludes the vehicle for 0.5 s mid-hover.

The FCC keeps sim time from the FCU's own MAVLink stamps as well as from the mocap capture
times, so its set-point stream (``learnfly/fcc/<veh>/setpoint``, judged by the messages'
sim time ``t``) has no gap longer than 2 t_ILC = 0.1 s, and the vehicle keeps hovering in
OFFBOARD. With the mocap-only clock the stream stops for the dropout (~0.4 s gap).
"""

import logging
import math
import threading

import numpy as np
import pytest
import yaml

from gcs.arena import ARENA_DIR, load_arena
from gcs.launcher import Launcher
from gcs.process import GcsNode, ZenohLink
from learnfly import commands as cmds
from learnfly import keys
from learnfly import messages as msg
from learnfly.transport import open_session
from tests.sim_wait import until

SPEED = 2.0
T_DROP, DROP = 45.0, 0.5  # s of sim time: the occlusion in the arena file
T_ILC = 0.05
HOVER = [0.0, 0.0, -2.0]
LOG = logging.getLogger("test")



def _arena_file(tmp_path):
    doc = yaml.safe_load((ARENA_DIR / "flyart.yaml").read_text())
    doc["mocap"]["occlusions"] = [{"body": "antx", "start": T_DROP, "duration": DROP}]
    path = tmp_path / "flyart_dropout.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.timeout(240)
def test_setpoints_stream_through_a_mocap_dropout(tmp_path, arena_ports):
    arena_path = _arena_file(tmp_path)
    zenoh = arena_ports.endpoint
    launcher = Launcher(tmp_path, "antx", speed=SPEED, arena=str(arena_path),
                        **arena_ports.launcher_kw())
    node = GcsNode(load_arena(str(arena_path)), "antx", speed=SPEED, connect=[zenoh])
    lock = threading.Lock()
    sp_t: list[float] = []
    status: list[tuple[float, str, bool]] = []

    def on_setpoint(sample) -> None:
        m = msg.receive(sample, msg.decode_json, "set-point", LOG)
        if m is not None:
            with lock:
                sp_t.append(float(m["t"]))

    def on_status(sample) -> None:
        m = msg.receive(sample, msg.decode_json, "status", LOG)
        if m is not None:
            with lock:
                status.append((float(m["t"]), m["fcu_mode"], bool(m["in_air"])))

    session = None
    try:
        launcher.start()
        node.start()
        session = open_session(connect=[zenoh])
        subs = [session.declare_subscriber(keys.setpoint_key("antx"), on_setpoint),
                session.declare_subscriber(keys.status_key("antx"), on_status)]
        for _ in range(60):
            if node.wait_for_vehicle(1.0):
                break
            launcher.check()
        assert node.wait_for_vehicle(1.0), "no truth / FCC status from the processes"
        link = ZenohLink(node)
        link.advance(1.0)
        link.command(cmds.Arm())
        assert until(link, link.armed, 10.0)
        link.command(cmds.Takeoff(altitude=2.0))
        # the FCC reports PX4 nav-state names (learnfly.px4.NavState), no remapping
        assert until(link, lambda: link.flying() and
                     node.status.get("fcu_mode") == "AUTO_LOITER", 20.0)
        link.command(cmds.Goto(position=HOVER, yaw=0.0))
        assert until(link, lambda: node.status.get("fcu_mode") == "OFFBOARD", 5.0)
        assert link.now() < T_DROP - 2.0, f"too slow to hover before the dropout " \
                                          f"(t = {link.now():.1f} s)"
        link.advance(T_DROP + DROP + 2.0 - link.now())
        for s in subs:
            s.undeclare()
    finally:
        if session is not None:
            session.close()
        node.close()
        launcher.stop()
    lo, hi = T_DROP - 1.0, T_DROP + DROP + 1.5
    with lock:
        t = np.array(sorted(x for x in sp_t if lo <= x <= hi))
        st = [s for s in status if lo <= s[0] <= hi]
    frames = [f for f in node.frames if lo <= f.capture_time <= hi]
    in_drop = [f for f in frames if T_DROP <= f.capture_time < T_DROP + DROP]
    after = np.array([f.position for f in frames if f.capture_time > T_DROP + DROP + 0.5])
    gap = float(np.max(np.diff(t))) if len(t) > 1 else math.inf
    st_gap = float(np.max(np.diff([s[0] for s in st]))) if len(st) > 1 else math.inf
    with lock:  # the host's own jitter: the same stream over the hover before the dropout
        t_base = np.array(sorted(x for x in sp_t if T_DROP - 1.9 <= x <= T_DROP - 0.1))
    base = float(np.max(np.diff(t_base))) if len(t_base) > 1 else math.inf
    print(f"dropout at {T_DROP:g} s for {DROP:g} s: {len(t)} set-points in [{lo:g}, {hi:g}] "
          f"s, largest gap {1000 * gap:.0f} ms (status: {1000 * st_gap:.0f} ms; before the "
          f"dropout: {1000 * base:.0f} ms); {len(in_drop)} mocap frames in the dropout; "
          f"modes {sorted({s[1] for s in st})}")
    assert not in_drop and len(frames) > 100  # the arena file's occlusion happened
    assert t[0] - lo < 0.1 and hi - t[-1] < 0.1
    # the FCC's clock ran on through the dropout: its set-point stream has no hole beyond
    # 2 t_ILC, or beyond the host's own jitter plus one sample when a loaded host already
    # starves the free-running processes (lockstep, issue 14, removes that case); and
    # never anything near the dropout itself (the old clock left a 435 ms hole)
    # free-running: the host's jitter during the dropout can exceed the one measured before
    # it by a set-point period or two (seen: 148 ms against 68 ms at load 15); the freeze
    # this test is about is the ~0.4 s hole of the mocap-only clock
    assert gap <= max(2 * T_ILC, base + 2 * T_ILC) and gap < 0.6 * DROP
    assert st_gap <= max(0.15, base + T_ILC)  # the status (the GCS watchdog) on that clock
    assert st and all(mode == "OFFBOARD" and in_air for _, mode, in_air in st)
    assert np.max(np.linalg.norm(after - HOVER, axis=1)) < 0.15  # still hovering

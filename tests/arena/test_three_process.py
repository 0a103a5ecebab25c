"""The arena as three processes over real UDP MAVLink and real Zenoh (issue 4 acceptance 1):
take off on mocap only, hover 20 s, fly the eight-shape once through the FCC's table at
20 Hz, land; the MCAP holds every channel at its rate."""

import math

import numpy as np
import pytest

from gcs.arena import load_arena
from gcs.flightlog import FlightLog, read_log
from gcs.launcher import Launcher
from gcs.learning.metrics import e_pos
from gcs.process import GcsNode, ZenohLink
from learnfly import commands as cmds
from learnfly.trajectory import EightShape
from tests.sim_wait import until

SPEED = 2.0



@pytest.mark.timeout(240)
def test_three_processes_fly_on_mocap_hover_eight_and_log(tmp_path, arena_ports):
    zenoh = arena_ports.endpoint
    flog = FlightLog(tmp_path).open()
    launcher = Launcher(tmp_path, "antx", speed=SPEED, **arena_ports.launcher_kw())
    node = GcsNode(load_arena("flyart"), "antx", speed=SPEED, flightlog=flog, connect=[zenoh])
    try:
        launcher.start()
        node.start()
        for _ in range(60):
            if node.wait_for_vehicle(1.0):
                break
            launcher.check()  # a child that died says why
        assert node.wait_for_vehicle(1.0), "no truth / FCC status from the processes"
        link = ZenohLink(node)
        link.advance(1.0)
        link.command(cmds.Arm())
        assert until(link, link.armed, 10.0)
        link.command(cmds.Takeoff(altitude=2.0))
        assert until(link, lambda: link.flying() and link.mode() == "AUTO_LOITER", 20.0)
        ref = EightShape()
        start = ref.start
        link.command(cmds.Goto(position=start.tolist(), yaw=0.0))
        link.advance(8.0)
        assert link.mode() == "OFFBOARD"
        t0 = link.now()
        link.advance(20.0)
        t, p = link.frames_since(t0)
        rms = math.sqrt(float(np.mean(np.sum((p[:, :2] - start[:2]) ** 2, axis=1))))
        print(f"three-process hover 20 s: horizontal RMS {100 * rms:.2f} cm, "
              f"{len(t)} mocap frames")
        assert rms < 0.03  # issue 4 acceptance 1
        # the eight once through a table at t_ILC = 0.05 s (U_0 = the reference)
        t_ilc = 0.05
        tt, pp = ref.sampled(t_ilc)
        ts = link.now() + 0.5
        link.command(cmds.Table(t_ilc=t_ilc, U=pp[:, :2], start=ts, hold_down=-2.0,
                                iteration=0))
        link.advance(ref.duration + 1.5)
        t, p = link.frames_since(ts)
        keep = t <= ts + ref.duration
        err = e_pos(p[keep, :2], ref.position(t[keep] - ts)[:, :2])
        print(f"three-process eight-shape, no learning: e_pos = {100 * err:.1f} cm")
        assert 0.3 < err < 1.2  # the closed loop of eq. (9.12) lags the eight (~0.8 m)
        link.command(cmds.Land())
        assert until(link, lambda: not link.flying(), 20.0)
    finally:
        node.close()
        launcher.stop()
        flog.close()
    log = read_log(tmp_path / "run.mcap")
    assert log.complete
    rates = {"/world/antx/truth": 240, "/mocap/antx/pose": 90, "/fcc/antx/setpoint": 18,
             "/fcc/antx/status": 15}
    for topic, low in rates.items():
        td = log.topics[topic]
        rate = (len(td) - 1) / (td.t.max() - td.t.min())
        print(f"{topic}: {len(td)} messages, {rate:.1f} Hz")
        assert rate > low, topic
    assert "/events" in log.topics and log.topics["/world/antx/tf"]

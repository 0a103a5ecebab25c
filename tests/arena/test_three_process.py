"""The arena as three processes over real UDP MAVLink and real Zenoh (issue 4 acceptance 1),
in lockstep (issue 14 item 6: the verdict does not depend on the host's load): take off on
mocap only, hover 20 s, fly the eight-shape once through the FCC's table at 20 Hz, land;
the MCAP holds every channel at its rate."""

import math
from contextlib import closing

import numpy as np
import pytest

from gcs.flightlog import FlightLog, read_log
from gcs.learning.metrics import e_pos
from learnfly import commands as cmds
from learnfly.trajectory import EightShape
from tests.arena_kit import hovering_lockstep
from tests.sim_wait import until


@pytest.mark.timeout(240)
def test_three_processes_fly_on_mocap_hover_eight_and_log(tmp_path, arena_ports):
    flog = FlightLog(tmp_path).open()
    ref = EightShape()
    start = ref.start
    with closing(flog), hovering_lockstep(tmp_path, arena_ports, start,
                                          flightlog=flog) as link:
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

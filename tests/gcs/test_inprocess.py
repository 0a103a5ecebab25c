"""The arena in-process: the vehicle flies on mocap alone through the FCC core."""

import numpy as np
import pytest

from gcs.inprocess import InProcessArena
from gcs.learning.metrics import e_pos
from learnfly import commands as cmds
from learnfly.px4 import LandedState, NavState
from learnfly.trajectory import EightShape
from tests.sim_wait import take_off_inprocess


@pytest.fixture
def arena():
    a = InProcessArena("antx", seed=3)
    a.run(1.0)  # mocap frames flow, the estimator converges on the ground
    return a


def test_flies_on_mocap_alone_hover_and_eight(arena):
    a = arena
    take_off_inprocess(a)
    est = a.sim.autopilot.estimator.status
    assert est.vision_fused and not est.gps_fused
    ref = EightShape()
    start = ref.start
    a.command(cmds.Goto(position=start.tolist(), yaw=0.0))
    assert a.run_until(lambda s: s.sim.nav_state == NavState.OFFBOARD, 2.0)
    a.run(6.0)
    errs = []
    for _ in range(200):  # 20 s hover
        a.run(0.1)
        errs.append(a.horizontal_error(start))
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert rms < 0.03  # issue 4 acceptance 1: horizontal RMS < 3 cm
    # the eight through a set-point table at t_ILC = 0.05 s (the reference itself, U_0)
    t_ilc = 0.05
    t, p = ref.sampled(t_ilc)
    t0 = a.sim.t + 0.5
    a.command(cmds.Table(t_ilc=t_ilc, U=p[:, :2].tolist(), start=t0, hold_down=-2.0, iteration=0))
    log = []
    a.sim.add_task(t_ilc, lambda s, tt: log.append((tt, s.truth.position.copy())), "log",
                   start_s=t0)
    a.run(ref.duration + 1.0)
    tl = np.array([x[0] for x in log]) - t0
    pl = np.array([x[1] for x in log])
    keep = tl <= ref.duration + 1e-9
    err = e_pos(pl[keep, :2], ref.position(tl[keep])[:, :2])
    assert 0.2 < err < 1.2  # no learning yet: the closed loop of eq. (9.12) lags the eight
    applied = [s for s in a.fcc.sent if s.j == 0]
    assert len(applied) >= ref.duration * 20
    a.command(cmds.Land())
    assert a.run_until(lambda s: s.sim.landed_state == LandedState.ON_GROUND, 15.0)


def test_gcs_silence_holds_then_lands(arena):
    a = arena
    take_off_inprocess(a)
    a.command(cmds.Goto(position=[0.5, 0.0, -2.0]))
    a.run(2.0)
    a.gcs_alive = False  # the GCS says nothing from here on
    a.run(2.0)
    assert a.fcc.gcs_lost and a.fcc.state == "gcs_lost_hold"
    assert a.sim.nav_state == NavState.OFFBOARD
    assert a.run_until(lambda s: s.fcc.state == "gcs_lost_land", 8.0)
    assert a.run_until(lambda s: s.sim.landed_state == LandedState.ON_GROUND, 15.0)

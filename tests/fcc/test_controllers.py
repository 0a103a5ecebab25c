"""The FCC's position controllers in the arena (in-process): selection and in-flight
switching from the GCS, internals on the status, fallback to PX4 hold on estimate loss."""

from dataclasses import replace

import numpy as np
import pytest

from fcc.core import CommandError
from gcs.arena import Occlusion, load_arena
from gcs.inprocess import InProcessArena
from learnfly import commands as cmds
from learnfly.px4 import NavState
from tests.sim_wait import take_off_inprocess


def _hover(arena=None) -> InProcessArena:
    a = InProcessArena("antx", arena or "flyart", seed=4)
    a.run(1.0)
    take_off_inprocess(a)
    a.command(cmds.Goto(position=[0.0, 0.0, -2.0], yaw=0.0))
    a.run(4.0)
    return a


def test_switch_to_l1_in_flight_holds_and_reports_internals():
    a = _hover()
    a.command(cmds.SelectController(name="l1"))
    a.run(5.0)
    st = a.fcc.status()
    assert st["controller"] == "l1" and "sigma_hat" in str(st["internals"])
    assert np.linalg.norm(a.truth.position - [0.0, 0.0, -2.0]) < 0.05
    rate = sum(1 for s in a.fcc.sent if s.t > a.sim.t - 1.0)
    assert rate == pytest.approx(100, abs=3)  # 100 Hz with an adaptive controller
    a.command(cmds.SelectController(name="px4"))
    a.run(2.0)
    assert a.fcc.status()["controller"] == "px4"


def test_mrac_hedging_follows_a_small_step():
    a = _hover()
    a.command(cmds.SelectController(name="mrac-hedging"))
    a.run(3.0)
    a.command(cmds.Goto(position=[0.05, 0.0, -2.0], yaw=0.0))
    a.run(6.0)
    assert a.sim.nav_state == NavState.OFFBOARD
    assert abs(a.truth.position[0] - 0.05) < 0.02
    assert a.fcc.controller.name == "mrac-hedging"  # no fallback


def test_estimate_loss_falls_back_to_px4_hold():
    arena = load_arena("flyart")
    arena = replace(arena, mocap=replace(arena.mocap,
                                         occlusions=(Occlusion("antx", 14.0, 0.5),)))
    a = _hover(arena)
    a.command(cmds.SelectController(name="l1"))
    a.run(14.5 - a.sim.t)
    assert a.fcc.controller.name == "px4"
    assert any("l1 fell back to px4 hold: estimate stale" in e for e in a.fcc.events)
    a.run(3.0)
    assert np.linalg.norm(a.truth.position[:2]) < 0.1


def test_unknown_controller_is_refused():
    a = InProcessArena("antx", seed=4)
    a.command(cmds.SelectController(name="pid"))
    a.run(0.01)  # the FCC takes the command at its next tick
    assert len(a.refused) == 1 and "controller 'pid': must be one of" in a.refused[0][1]
    assert a.fcc.rejected_commands == 1 and a.fcc.controller.name == "px4"
    with pytest.raises(CommandError, match="controller 'pid': must be one of"):
        a.fcc.on_command(a.sim.t, cmds.SelectController(name="pid"))


def test_silc_learns_the_eight_on_the_l1_loop():
    """§10.4.1: S-ILC on the L1-augmented loop converges (before: L1 fell back to PX4 hold
    1.7 s into the first learnt trial, e_pos 81 -> 75 cm, then U_2 left the arena)."""
    from pathlib import Path

    from gcs.links import InProcessLink
    from gcs.mission import load_mission
    from gcs.runner import MissionRunner

    m = load_mission(Path(__file__).resolve().parents[2] / "missions/eight_antx_silc_l1.yaml")
    m = replace(m, learning=replace(m.learning, iterations=3))
    world = InProcessArena("antx", m.arena, seed=0)
    world.run(1.0)
    res = MissionRunner(m, InProcessLink(world), progress=lambda s: None).run()
    e = res.e_pos
    assert world.fcc.controller.name == "l1"  # no fallback
    assert e[0] > 0.7 and e[1] < 0.2 and e[2] < 0.05, e

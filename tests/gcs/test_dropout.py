"""Mocap dropouts mid-hover (issue 4 acceptance 3), in-process with the arena's camera
model: a 0.5 s occlusion is coasted through; one longer than the failsafe time lands."""

from dataclasses import replace

import numpy as np

from gcs.arena import Occlusion, load_arena
from gcs.inprocess import InProcessArena
from learnfly import commands as cmds
from learnfly.px4 import LandedState, NavState
from tests.sim_wait import take_off_inprocess


def _hovering(occlusion: Occlusion) -> InProcessArena:
    arena = load_arena("flyart")
    arena = replace(arena, mocap=replace(arena.mocap, occlusions=(occlusion,)))
    a = InProcessArena("antx", arena, seed=5)
    a.run(1.0)
    take_off_inprocess(a)
    a.command(cmds.Goto(position=[0.0, 0.0, -2.0], yaw=0.0))
    a.run(occlusion.start - a.sim.t - 0.1)
    return a


def test_half_second_dropout_is_coasted_within_10_cm():
    a = _hovering(Occlusion("antx", start=14.0, duration=0.5))
    worst = 0.0
    for _ in range(150):  # 0.1 s before to 1.4 s after the occlusion
        a.run(0.01)
        worst = max(worst, float(np.linalg.norm(a.truth.position - [0.0, 0.0, -2.0])))
    print(f"0.5 s mocap dropout: worst deviation {100 * worst:.2f} cm")
    assert worst < 0.10
    assert a.sim.nav_state == NavState.OFFBOARD  # no failsafe
    assert a.mocap.frames_dropped == 50  # 0.5 s at 100 Hz


def test_long_dropout_lands():
    a = _hovering(Occlusion("antx", start=14.0, duration=30.0))
    assert a.run_until(lambda s: s.sim.nav_state == NavState.DESCEND, 3.0)  # NOAID 1 s
    assert a.run_until(lambda s: s.sim.landed_state == LandedState.ON_GROUND, 20.0)
    assert any("no local position" in m for _, m in a.texts)  # the FCU's STATUSTEXT

"""``between_iterations: land`` does what it says: after each trial (but the last) the
vehicle lands, is disarmed, re-arms and takes off before settling for the next trial, and
S-ILC still converges (in-process, sim time)."""

from dataclasses import replace

import numpy as np

from gcs.links import InProcessLink
from gcs.mission import load_mission
from gcs.runner import MissionRunner
from learnfly.px4 import LandedState


def _fly(between: str):
    from gcs.inprocess import InProcessArena

    m = replace(load_mission("missions/eight_antx_silc.yaml"), between=between)
    arena = InProcessArena(m.vehicle, m.arena, seed=m.seed, profile=m.profile)
    touchdowns, arms = [], []
    state = {"landed": arena.sim.landed_state, "armed": arena.sim.armed}

    def watch(sim, t: float) -> None:
        if sim.landed_state == LandedState.ON_GROUND and state["landed"] != sim.landed_state:
            touchdowns.append(t)
        if sim.armed and not state["armed"]:
            arms.append(t)
        state["landed"], state["armed"] = sim.landed_state, sim.armed

    arena.sim.add_task(arena.TICK, watch, "watch")
    arena.run(1.0)
    result = MissionRunner(m, InProcessLink(arena), progress=lambda s: None).run()
    return result, touchdowns, arms


def test_land_between_trials_lands_rearms_and_still_learns():
    result, touchdowns, arms = _fly("land")
    starts = [t.t_start for t in result.trials]
    assert len(result.trials) == 3
    # one touchdown and one re-arm between each pair of trials, plus the final landing
    assert len(touchdowns) == 3 and len(arms) == 3, (touchdowns, arms)
    for k in range(2):
        assert starts[k] < touchdowns[k] < arms[k + 1] < starts[k + 1]
    e = np.array(result.e_pos)
    assert e[2] <= 0.10 * e[0] and e[2] < 0.06, e
    assert e[1] < 0.5 * e[0], e


def test_hover_between_trials_lands_once():
    result, touchdowns, arms = _fly("hover")
    assert len(touchdowns) == 1 and len(arms) == 1
    # pinned: the in-process arena is deterministic (through fcu-sim's MAVLink endpoint
    # since the lockstep change; 81.23 / 13.63 / 4.58 cm before it)
    assert np.allclose(np.round(100 * np.array(result.e_pos), 2), [81.34, 13.61, 4.60])

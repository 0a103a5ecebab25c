"""ZenohLink.check (supervision without a launcher, processes started by hand): the world
truth silent for 5 s of wall time -> fcu-sim lost; the FCC's status 2 s of sim time old ->
fcc lost; both raise ArenaLostError naming the process, so no wait lasts forever."""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest

from gcs.process import ArenaLostError, ZenohLink
from learnfly.clock import SimClock


def _node(truth_age_wall: float, status_age_sim: float, status_age_wall: float = 10.0):
    clock = SimClock(1.0)
    clock.observe(100.0)
    clock._wall = time.monotonic() - truth_age_wall  # the newest truth arrived back then
    now = clock.now()
    return SimpleNamespace(clock=clock, status={"state": "hold"},
                           status_time=now - status_age_sim,
                           status_wall=time.monotonic() - status_age_wall, speed=1.0)


def test_a_live_arena_passes():
    ZenohLink(_node(0.0, 0.1)).check()


def test_silent_truth_names_fcu_sim():
    with pytest.raises(ArenaLostError, match="no world truth for 6.0 s") as e:
        ZenohLink(_node(6.0, 0.0)).check()
    assert e.value.who == "fcu_sim"


def test_a_starved_fcc_is_not_a_dead_one():
    ZenohLink(_node(0.0, 3.0, status_age_wall=1.0)).check()  # old in sim, but it talks


def test_stale_status_names_the_fcc():
    with pytest.raises(ArenaLostError, match="no FCC status for 3.0 s of sim time") as e:
        ZenohLink(_node(0.0, 3.0)).check()
    assert e.value.who == "fcc"


def test_the_watchers_error_comes_first():
    def watch():
        raise ArenaLostError("mocap", "mocap (pid 1) killed by SIGKILL")
    with pytest.raises(ArenaLostError, match="mocap"):
        ZenohLink(_node(6.0, 3.0), watch=watch).check()

"""The commander's per-tick failsafe shortcut (:class:`fcu_sim.failsafe.Watch`): whenever
``calm`` says so, the full :func:`evaluate` decides nothing, over a grid of situations; and
it is not calm where a failsafe acts."""

from __future__ import annotations

import itertools
import math

from fcu_sim.failsafe import Action, Decision, Situation, evaluate, watch
from learnfly.px4 import NavState, ParamStore

MODES = (NavState.OFFBOARD, NavState.AUTO_LOITER, NavState.AUTO_LAND, NavState.DESCEND,
         NavState.POSCTL, NavState.AUTO_MISSION)


def _grid():
    for (mode, flying, pos_valid, pos_sps, active, fence, sp_time, hold_until,
         t) in itertools.product(MODES, (False, True), (False, True), (False, True),
                                 (False, True), (None, True, False), (-math.inf, 9.9, 9.0),
                                 (math.inf, 10.0, 20.0), (10.0, 10.5)):
        yield Situation(t=t, nav_state=mode, flying=flying, position_valid=pos_valid,
                        offboard_position_setpoints=pos_sps, offboard_sp_time=sp_time,
                        active=active, hold_until=hold_until, geofence_contains=fence,
                        geofence_breached=False)


def test_calm_means_evaluate_decides_nothing():
    params = ParamStore()
    calm = acting = 0
    for s in _grid():
        manual = s.nav_state in (NavState.POSCTL, NavState.ALTCTL)
        w = watch(s.nav_state, s.flying, s.offboard_position_setpoints, s.active,
                  s.geofence_contains is not None, manual, params)
        d = evaluate(s, params)
        if w.calm(s.t, s.position_valid, s.offboard_sp_time, s.hold_until):
            calm += 1
            assert d == Decision(), s
        elif d.action is not Action.NONE:
            acting += 1
    assert calm > 100 and acting > 100  # both branches are exercised


def test_the_watch_sees_each_trigger():
    p = ParamStore()
    loss_t = p["COM_OF_LOSS_T"]
    off = watch(NavState.OFFBOARD, True, True, False, False, False, p)
    assert off.calm(10.0, True, 10.0 - loss_t, math.inf)  # exactly at the timeout: alive
    assert not off.calm(10.0, True, 10.0 - loss_t - 0.01, math.inf)  # offboard lost
    assert not off.calm(10.0, False, 10.0, math.inf)  # position lost in a position mode
    att = watch(NavState.OFFBOARD, True, False, False, False, False, p)
    assert att.calm(10.0, False, 10.0, math.inf)  # attitude set-points need no position
    held = watch(NavState.AUTO_LOITER, True, False, True, False, False, p)
    assert held.calm(14.9, True, -math.inf, 15.0) and not held.calm(15.0, True, -math.inf, 15.0)
    assert not watch(NavState.AUTO_LOITER, True, False, False, True, False, p).calm(
        10.0, True, -math.inf, math.inf)  # a fence: evaluated every tick
    assert not watch(NavState.POSCTL, True, False, False, False, True, p).calm(
        10.0, True, -math.inf, math.inf)  # manual control: evaluated every tick

"""The manual-control loss failsafe (fcu_sim.failsafe): NAV_RCL_ACT picks the action in
POSCTL / ALTCTL when MANUAL_CONTROL stops for COM_RC_LOSS_T; and the commander applies it."""

from __future__ import annotations

import math

import pytest

from fcu_sim.failsafe import Action, Situation, evaluate
from fcu_sim.harness import Simulation
from fcu_sim.manual_control import Sticks
from learnfly.px4 import NavState, ParamStore


def _situation(**kw) -> Situation:
    base = dict(t=10.0, nav_state=NavState.POSCTL, flying=True, position_valid=True,
                offboard_position_setpoints=False, offboard_sp_time=-math.inf, active=False,
                hold_until=math.inf, geofence_contains=None, geofence_breached=False,
                manual_lost=True)
    return Situation(**{**base, **kw})


@pytest.mark.parametrize("act, action", [(0, Action.HOLD_THEN_LAND), (1, Action.HOLD_THEN_LAND),
                                         (2, Action.RTL), (3, Action.LAND),
                                         (5, Action.TERMINATE), (6, Action.TERMINATE)])
def test_nav_rcl_act_picks_the_action(act, action):
    p = ParamStore()
    p.set("NAV_RCL_ACT", act)
    d = evaluate(_situation(), p)
    assert d.action is action and (2, "Failsafe: manual control lost") in d.messages
    if action is Action.HOLD_THEN_LAND:
        assert d.hold_until == math.inf  # PX4 Hold: no landing after COM_FAIL_ACT_T


def test_no_action_on_the_ground_or_with_sticks():
    p = ParamStore()
    assert evaluate(_situation(flying=False), p).action is Action.NONE
    assert evaluate(_situation(manual_lost=False), p).action is Action.NONE


def test_the_commander_returns_when_the_sticks_stop():
    sim = Simulation.create("antx", seed=4, setpoint_delay=0.0)
    sim.run(1.0)
    assert sim.arm() and sim.takeoff()
    sim.run(8.0)
    cmd = sim.commander
    assert cmd.reposition(sim.t, [3.0, 0.0, math.nan])[0]  # away from home: RTL is seen
    sim.run(6.0)
    cmd.manual_input(sim.t, Sticks(0, 0, 0, 0, sim.t))
    assert cmd.set_mode(NavState.POSCTL, sim.t)[0]
    t0 = sim.t
    while sim.nav_state == NavState.POSCTL and sim.t - t0 < 2.0:
        sim.run(0.01)
    assert sim.nav_state == NavState.AUTO_RTL  # NAV_RCL_ACT default 2
    assert sim.t - t0 == pytest.approx(0.5, abs=0.02)  # COM_RC_LOSS_T

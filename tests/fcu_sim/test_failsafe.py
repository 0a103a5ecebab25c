"""The failsafe decisions on their own: position loss, geofence actions (edge-triggered),
offboard loss for each ``COM_OBL_RC_ACT``, the end of a failsafe hold, and priorities."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from fcu_sim.failsafe import Action, Situation, evaluate, needs_position
from learnfly.px4 import NavState, ParamStore

FLYING = Situation(t=10.0, nav_state=NavState.OFFBOARD, flying=True, position_valid=True,
                   offboard_position_setpoints=True, offboard_sp_time=9.95, active=False,
                   hold_until=math.inf, geofence_contains=True, geofence_breached=False)


def test_nothing_wrong_is_no_action_and_no_message():
    d = evaluate(FLYING, ParamStore())
    assert d.action is Action.NONE and d.messages == () and d.geofence_breached is False


def test_position_loss_in_a_position_mode_descends_first():
    s = replace(FLYING, position_valid=False, offboard_sp_time=0.0)  # offboard lost too
    d = evaluate(s, ParamStore())
    assert d.action is Action.DESCEND
    assert d.messages == ((2, "Failsafe: no local position, descending"),)
    assert d.geofence_breached is None  # the fence was not looked at


def test_position_loss_is_harmless_with_attitude_setpoints_or_on_the_ground():
    assert not needs_position(NavState.OFFBOARD, offboard_position_setpoints=False)
    s = replace(FLYING, position_valid=False, offboard_position_setpoints=False)
    assert evaluate(s, ParamStore()).action is Action.NONE
    s = replace(FLYING, position_valid=False, flying=False, nav_state=NavState.AUTO_LOITER)
    assert evaluate(s, ParamStore()).action is Action.NONE


@pytest.mark.parametrize("gf_action, action, texts", [
    (0, Action.NONE, []),
    (1, Action.NONE, ["Geofence breached"]),
    (2, Action.HOLD_THEN_LAND, ["Geofence breached", "Failsafe: geofence, holding then landing"]),
    (3, Action.RTL, ["Geofence breached"]),
    (4, Action.TERMINATE, ["Geofence breached"]),
    (5, Action.LAND, ["Geofence breached", "Failsafe: geofence, landing"]),
])
def test_geofence_breach_acts_by_gf_action_once(gf_action, action, texts):
    params = ParamStore({"GF_ACTION": gf_action})
    out = replace(FLYING, geofence_contains=False)
    d = evaluate(out, params)
    assert d.action is action and [m for _, m in d.messages] == texts
    assert d.geofence_breached is True
    if action is Action.HOLD_THEN_LAND:
        assert d.hold_until == pytest.approx(10.0 + params["COM_FAIL_ACT_T"])
    if action is Action.TERMINATE:
        assert d.reason == "geofence termination"
    again = evaluate(replace(out, geofence_breached=True), params)  # still outside
    assert again.action is Action.NONE and again.messages == ()


def test_geofence_ignores_an_invalid_position_and_the_ground():
    p = ParamStore({"GF_ACTION": 2})
    assert evaluate(replace(FLYING, geofence_contains=False, position_valid=False,
                            offboard_position_setpoints=False), p).geofence_breached is False
    # on the ground nothing acts and the flag is kept (the pre-arm check sets it while
    # disarmed; arming clears it, so a vehicle armed outside acts at take-off)
    for flag in (False, True):
        d = evaluate(replace(FLYING, geofence_contains=False, flying=False,
                             geofence_breached=flag), p)
        assert d.action is Action.NONE and d.geofence_breached is flag
    assert evaluate(replace(FLYING, geofence_contains=None), p).geofence_breached is None


@pytest.mark.parametrize("obl_act, action", [
    (0, Action.HOLD_THEN_LAND), (1, Action.HOLD_THEN_LAND), (2, Action.HOLD_THEN_LAND),
    (3, Action.RTL), (4, Action.LAND), (5, Action.HOLD_THEN_LAND), (6, Action.TERMINATE),
    (7, Action.TERMINATE),
])
def test_offboard_loss_after_com_of_loss_t_by_com_obl_rc_act(obl_act, action):
    params = ParamStore({"COM_OBL_RC_ACT": obl_act})
    loss_t = params["COM_OF_LOSS_T"]
    assert evaluate(replace(FLYING, offboard_sp_time=10.0 - loss_t), params).action is \
        Action.NONE  # exactly COM_OF_LOSS_T: not yet
    d = evaluate(replace(FLYING, offboard_sp_time=10.0 - loss_t - 0.01), params)
    assert d.action is action
    assert d.messages == ((2, "Failsafe: offboard set-points lost"),)
    if action is Action.HOLD_THEN_LAND:
        assert d.hold_until == pytest.approx(10.0 + params["COM_FAIL_ACT_T"])
    if action is Action.TERMINATE:
        assert d.reason == "offboard loss"


def test_a_warning_breach_and_an_offboard_loss_in_one_tick_say_both():
    params = ParamStore({"GF_ACTION": 1, "COM_OBL_RC_ACT": 4})
    d = evaluate(replace(FLYING, geofence_contains=False, offboard_sp_time=0.0), params)
    assert d.action is Action.LAND and d.geofence_breached is True
    assert [m for _, m in d.messages] == ["Geofence breached",
                                          "Failsafe: offboard set-points lost"]
    assert d.messages[0][0] == 4  # a warning, not critical


def test_the_failsafe_hold_ends_in_a_landing():
    held = replace(FLYING, nav_state=NavState.AUTO_LOITER, active=True, hold_until=15.0)
    assert evaluate(held, ParamStore()).action is Action.NONE
    d = evaluate(replace(held, t=15.0), ParamStore())
    assert d.action is Action.LAND and d.hold_until == math.inf
    assert d.messages == ((2, "Failsafe: landing"),)
    # a hold the pilot asked for (no failsafe in progress) never ends by itself
    assert evaluate(replace(held, t=99.0, active=False), ParamStore()).action is Action.NONE

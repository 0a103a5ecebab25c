"""Failsafe core: which action a loss of position, a geofence breach or a lost offboard
stream calls for, as PX4's ``commander/failsafe`` decides it (``docs/fcu_sim.md``,
"Failsafes").

A pure function of the vehicle's situation (:class:`Situation`) and the parameters; the
commander applies the :class:`Decision` (mode change, disarm, status texts). The checks run
in PX4's priority order: position loss, then the geofence, then offboard loss, then the end
of a failsafe hold.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from learnfly.px4 import NavState, ParamStore

SEV_CRITICAL = 2  # MAV_SEVERITY_CRITICAL
SEV_WARNING = 4  # MAV_SEVERITY_WARNING

# modes that fly on the estimated position (an offboard stream of position set-points too)
POSITION_MODES = (NavState.AUTO_LOITER, NavState.POSCTL, NavState.AUTO_RTL,
                  NavState.AUTO_TAKEOFF, NavState.AUTO_LAND, NavState.AUTO_MISSION,
                  NavState.ORBIT)


class Action(enum.Enum):
    """What the commander does about a failsafe."""

    NONE = "none"
    DESCEND = "descend"  # open-loop descent: no position to hold
    HOLD_THEN_LAND = "hold_then_land"  # hold for COM_FAIL_ACT_T (no RC to take over), land
    LAND = "land"
    RTL = "rtl"
    TERMINATE = "terminate"  # disarm in the air (PX4 terminate / disarm)


@dataclass(frozen=True)
class Situation:
    """What the failsafe checks see, one position-loop tick."""

    t: float  # sim time, s
    nav_state: NavState
    flying: bool  # landed state is not ON_GROUND
    position_valid: bool
    offboard_position_setpoints: bool  # the offboard set-point is a trajectory set-point
    offboard_sp_time: float  # sim time of the last valid offboard set-point
    active: bool  # a failsafe is already in progress
    hold_until: float  # end of the current failsafe hold (inf: none)
    geofence_contains: bool | None  # the estimate is inside the fence (None: no fence)
    geofence_breached: bool  # the previous tick's breach flag
    manual_lost: bool = False  # in POSCTL / ALTCTL without manual input for COM_RC_LOSS_T


@dataclass(frozen=True)
class Decision:
    """The outcome of :func:`evaluate`."""

    action: Action = Action.NONE
    messages: tuple[tuple[int, str], ...] = ()  # (MAV_SEVERITY, text), in order
    reason: str = ""  # the disarm reason of TERMINATE
    hold_until: float | None = None  # the new end of the failsafe hold (None: unchanged)
    geofence_breached: bool | None = None  # the new breach flag (None: not evaluated)


def needs_position(nav_state: NavState, offboard_position_setpoints: bool) -> bool:
    """Whether ``nav_state`` flies on the estimated position."""
    return nav_state in POSITION_MODES or (nav_state == NavState.OFFBOARD
                                           and offboard_position_setpoints)


@dataclass(frozen=True)
class Watch:
    """The per-tick part of :func:`evaluate` while the mode, the landed state, the kind of
    offboard set-point, the failsafe flag, the fence and the parameters stay as they are:
    built once by :func:`watch`, then :meth:`calm` tells with a few float comparisons
    whether ``evaluate`` would return the empty :class:`Decision` (nothing to apply), so
    that the commander's steady tick skips the full evaluation."""

    always: bool  # the geofence or the manual-loss check runs: evaluate every tick
    position_needed: bool  # flying in a mode that needs the position: its loss acts
    offboard_loss_t: float  # COM_OF_LOSS_T in OFFBOARD, inf in the other modes
    hold: bool  # a failsafe hold in AUTO_LOITER whose end is watched

    def calm(self, t: float, position_valid: bool, offboard_sp_time: float,
             hold_until: float) -> bool:
        """True if :func:`evaluate` would decide nothing (no action, no message, the
        breach flag not evaluated) at sim time ``t``."""
        return not self.always and (position_valid or not self.position_needed) and \
            not t - offboard_sp_time > self.offboard_loss_t and \
            not (self.hold and t >= hold_until)


def watch(nav_state: NavState, flying: bool, offboard_position_setpoints: bool, active: bool,
          fence: bool, manual: bool, params: ParamStore) -> Watch:
    """The :class:`Watch` of a situation (``fence``: a geofence is evaluated, i.e.
    ``geofence_contains`` is not None; ``manual``: a manual mode, where ``manual_lost``
    is evaluated)."""
    offboard = nav_state == NavState.OFFBOARD
    return Watch(always=fence or manual,
                 position_needed=flying and needs_position(nav_state,
                                                           offboard_position_setpoints),
                 offboard_loss_t=params["COM_OF_LOSS_T"] if offboard else math.inf,
                 hold=active and nav_state == NavState.AUTO_LOITER)


def evaluate(s: Situation, params: ParamStore) -> Decision:
    """The failsafe action for situation ``s``.

    Parameters
    ----------
    s : Situation
        The vehicle's situation this tick.
    params : ParamStore
        ``GF_ACTION``, ``COM_OF_LOSS_T``, ``COM_OBL_RC_ACT``, ``COM_FAIL_ACT_T``.

    Returns
    -------
    Decision
        The action (``Action.NONE`` when nothing is wrong), with the status texts to send.
    """
    if s.flying and not s.position_valid and needs_position(s.nav_state,
                                                            s.offboard_position_setpoints):
        return Decision(Action.DESCEND,
                        ((SEV_CRITICAL, "Failsafe: no local position, descending"),))
    messages: tuple[tuple[int, str], ...] = ()
    breached = None
    if s.geofence_contains is not None:
        fence = _geofence(s, params)
        if fence.action is not Action.NONE:
            return fence
        messages, breached = fence.messages, fence.geofence_breached
    if s.manual_lost and s.flying:
        return _manual_loss(params, messages, breached)
    if s.nav_state == NavState.OFFBOARD and s.t - s.offboard_sp_time > params["COM_OF_LOSS_T"]:
        return _offboard_loss(s, params, messages + (
            (SEV_CRITICAL, "Failsafe: offboard set-points lost"),), breached)
    if s.active and s.nav_state == NavState.AUTO_LOITER and s.t >= s.hold_until:
        return Decision(Action.LAND, messages + ((SEV_CRITICAL, "Failsafe: landing"),),
                        hold_until=math.inf, geofence_breached=breached)
    return Decision(messages=messages, geofence_breached=breached)


def _geofence(s: Situation, params: ParamStore) -> Decision:
    """A new breach of the arena box by the estimated position (as PX4): ``GF_ACTION``
    0 none, 1 warn, 2 hold then land, 3 return, 4 terminate, 5 land."""
    inside = bool(s.geofence_contains) or not s.position_valid
    if not s.flying:  # a breach acts in the air: one armed outside (forced) acts at take-off
        return Decision(geofence_breached=False if inside else s.geofence_breached)
    if inside or s.geofence_breached:
        return Decision(geofence_breached=not inside)
    action = int(params["GF_ACTION"])
    if action == 0:
        return Decision(geofence_breached=True)
    said = ((SEV_CRITICAL if action > 1 else SEV_WARNING, "Geofence breached"),)
    if action == 1:
        return Decision(messages=said, geofence_breached=True)
    if action == 3:
        return Decision(Action.RTL, said, geofence_breached=True)
    if action == 4:
        return Decision(Action.TERMINATE, said, reason="geofence termination",
                        geofence_breached=True)
    if action == 5:
        return Decision(Action.LAND, said + ((SEV_CRITICAL, "Failsafe: geofence, landing"),),
                        geofence_breached=True)
    return Decision(Action.HOLD_THEN_LAND, said + (
        (SEV_CRITICAL, "Failsafe: geofence, holding then landing"),),
        hold_until=s.t + params["COM_FAIL_ACT_T"], geofence_breached=True)


def _manual_loss(params: ParamStore, messages: tuple[tuple[int, str], ...],
                 breached: bool | None) -> Decision:
    """No MANUAL_CONTROL for ``COM_RC_LOSS_T`` in POSCTL / ALTCTL: ``NAV_RCL_ACT`` 1 hold,
    2 return, 3 land, 5 terminate, 6 disarm (lockdown); 0 (disabled) holds as well, since
    the manual modes cannot fly on without sticks."""
    action = int(params["NAV_RCL_ACT"])
    said = messages + ((SEV_CRITICAL, "Failsafe: manual control lost"),)
    if action == 2:
        return Decision(Action.RTL, said, geofence_breached=breached)
    if action == 3:
        return Decision(Action.LAND, said, geofence_breached=breached)
    if action in (5, 6):
        return Decision(Action.TERMINATE, said, reason="manual control loss",
                        geofence_breached=breached)
    return Decision(Action.HOLD_THEN_LAND, said, hold_until=math.inf,
                    geofence_breached=breached)


def _offboard_loss(s: Situation, params: ParamStore, messages: tuple[tuple[int, str], ...],
                   breached: bool | None) -> Decision:
    """No valid offboard set-point for ``COM_OF_LOSS_T``: ``COM_OBL_RC_ACT`` 3 return,
    4 land, 6/7 terminate / disarm; 0-2 and 5 (position, altitude, manual, hold) hold,
    then land, since there is no RC to take over."""
    action = int(params["COM_OBL_RC_ACT"])
    if action == 4:
        return Decision(Action.LAND, messages, geofence_breached=breached)
    if action == 3:
        return Decision(Action.RTL, messages, geofence_breached=breached)
    if action in (6, 7):
        return Decision(Action.TERMINATE, messages, reason="offboard loss",
                        geofence_breached=breached)
    return Decision(Action.HOLD_THEN_LAND, messages,
                    hold_until=s.t + params["COM_FAIL_ACT_T"], geofence_breached=breached)

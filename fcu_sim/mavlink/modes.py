"""MAVLink standard modes: AVAILABLE_MODES and CURRENT_MODE (pure).

PX4 v1.14 predates the standard-modes protocol (v1.15 added it); this follows v1.15's
``standard_modes.hpp`` mapping of PX4 modes to MAV_STANDARD_MODE and its mode names, so a
client that asks (QGroundControl 4.4+, MAVSDK) gets the modes this simulation flies.
AVAILABLE_MODES answers MAV_CMD_REQUEST_MESSAGE(435, index) (index 0: every mode, one
message each); CURRENT_MODE is streamed and requestable. Neither message is in
pymavlink's ``common`` here, so they come from its ``development`` dialect (same wire
format, as MAVLink moved them to ``common`` later).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import development as dev

from learnfly.px4 import NavState

AVAILABLE_MODES_ID, CURRENT_MODE_ID = 435, 436
NOT_USER_SELECTABLE = 2  # MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
ADVANCED = 1  # MAV_MODE_PROPERTY_ADVANCED
# (mode, standard mode, name, properties): the modes PX4 lists, in its order
MODES = (
    (NavState.MANUAL, 0, "Manual", 0),
    (NavState.STABILIZED, 0, "Stabilized", 0),
    (NavState.ACRO, 0, "Acro", ADVANCED),
    (NavState.ALTCTL, 4, "Altitude", 0),
    (NavState.POSCTL, 1, "Position", 0),
    (NavState.AUTO_LOITER, 0, "Hold", 0),
    (NavState.AUTO_MISSION, 6, "Mission", 0),
    (NavState.AUTO_RTL, 5, "Return", 0),
    (NavState.AUTO_LAND, 7, "Land", 0),
    (NavState.AUTO_TAKEOFF, 8, "Takeoff", 0),
    (NavState.ORBIT, 2, "Orbit", NOT_USER_SELECTABLE),
    (NavState.OFFBOARD, 0, "Offboard", ADVANCED),
)
_STANDARD = {m: s for m, s, _, _ in MODES}


def available_modes(index: int) -> list:
    """AVAILABLE_MODES for mode ``index`` (1-based), or all of them for 0; [] if none."""
    n = len(MODES)
    picks = range(1, n + 1) if index == 0 else [index] if 1 <= index <= n else []
    out = []
    for k in picks:
        mode, std, name, props = MODES[k - 1]
        out.append(dev.MAVLink_available_modes_message(n, k, std, mode.custom_mode, props,
                                                       name.encode()))
    return out


def current_mode(commander):
    """CURRENT_MODE: the mode flown, its standard mode, and the one the user asked for."""
    nav = commander.nav_state
    shown = NavState.AUTO_LAND if nav == NavState.DESCEND else nav
    return dev.MAVLink_current_mode_message(_STANDARD.get(shown, 0), nav.custom_mode,
                                            commander.user_mode.custom_mode)

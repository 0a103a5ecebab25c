"""FCU telemetry for the flight log: the autopilot's estimate and set-points as one JSON
body (issue 13, item 6), published by ``fcu-sim`` on ``learnfly/fcu/<veh>/telemetry`` and
reusable by the in-process arena. Pure: a function of the autopilot's state.

Body fields (NaN becomes null in :func:`learnfly.messages.encode_json`):

| field | meaning |
| --- | --- |
| ``position``, ``velocity`` | the estimate, NED m and m/s |
| ``quaternion`` | the estimated attitude, body FRD -> NED, [w, x, y, z] |
| ``q_sp`` | attitude set-point [w, x, y, z]; null when idle or flying on body rates |
| ``thrust_sp`` | normalised collective thrust 0..1 to the allocator; null when idle |
| ``rates_sp`` | body-rate set-point, rad/s; null when idle |
| ``mode`` | :class:`learnfly.px4.NavState` name (``DESCEND``: the failsafe descent) |
| ``armed``, ``landed`` | booleans; landed = landed state ON_GROUND |
| ``landed_state`` | :class:`learnfly.px4.LandedState` name |

"Idle" is disarmed, or armed on the ground with nothing asking to take off: the motors are
off and there is no set-point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from learnfly.px4 import LandedState

if TYPE_CHECKING:
    from fcu_sim.autopilot import Autopilot

FIELDS = ("position", "velocity", "quaternion", "q_sp", "thrust_sp", "rates_sp", "mode",
          "armed", "landed", "landed_state")


def digest(autopilot: Autopilot) -> dict[str, Any]:
    """The telemetry body of ``autopilot`` now (plain lists, floats, str and bool).

    Parameters
    ----------
    autopilot : Autopilot
        The autopilot core (``sim.autopilot`` of a :class:`fcu_sim.harness.Simulation`).

    Returns
    -------
    dict
        The fields of :data:`FIELDS`, in that order; see the module docstring.
    """
    est = autopilot.estimator
    cmd = autopilot.commander
    active = autopilot.controlling
    return {
        "position": [float(v) for v in est.position],
        "velocity": [float(v) for v in est.velocity],
        "quaternion": [float(v) for v in est.q],
        "q_sp": [float(v) for v in autopilot.q_sp]
        if active and not autopilot.body_rate_control else None,
        "thrust_sp": float(autopilot.collective_thrust) if active else None,
        "rates_sp": [float(v) for v in autopilot.rate_sp] if active else None,
        "mode": cmd.nav_state.name,
        "armed": bool(cmd.armed),
        "landed": cmd.landed_state == LandedState.ON_GROUND,
        "landed_state": cmd.landed_state.name,
    }

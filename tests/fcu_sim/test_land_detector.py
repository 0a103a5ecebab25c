"""The land detector on its own: take-off, in air, and the two ground-contact rules (low
thrust and still; an open-loop descent whose dead-reckoned vz stops changing)."""

from __future__ import annotations

import numpy as np

from fcu_sim.land_detector import LandDetector
from learnfly.px4 import LandedState, NavState, ParamStore

DT = 0.01  # s: the position-loop period
STILL = np.zeros(3)


def _run(ld: LandDetector, t0: float, seconds: float, **kw) -> tuple[float, list[float]]:
    """Tick ``ld`` for ``seconds``; return the end time and the times a landing was seen."""
    kw.setdefault("position", np.array([0.0, 0.0, -1.0]))
    kw.setdefault("velocity", STILL)
    kw.setdefault("velocity_valid", True)
    kw.setdefault("home_down", 0.0)
    kw.setdefault("nav_state", NavState.AUTO_LOITER)
    kw.setdefault("thrust", 0.5)
    kw.setdefault("wants_takeoff", False)
    landed = []
    t = t0
    for _ in range(round(seconds / DT)):
        t += DT
        if ld.update(t, **kw):
            landed.append(t)
    return t, landed


def test_takeoff_then_in_air_above_the_takeoff_height():
    ld = LandDetector(ParamStore())
    ld.on_arm()
    t, _ = _run(ld, 0.0, 0.1)
    assert ld.state == LandedState.ON_GROUND  # nothing asks to climb
    t, _ = _run(ld, t, 0.02, wants_takeoff=True, position=np.zeros(3))
    assert ld.state == LandedState.TAKEOFF and not ld.took_off
    t, _ = _run(ld, t, 0.1, position=np.array([0.0, 0.0, -0.2]), velocity=np.array([0, 0, -1.]))
    assert ld.state == LandedState.TAKEOFF  # 0.2 m is not above 0.3 m
    _run(ld, t, 0.1, position=np.array([0.0, 0.0, -0.35]), velocity=np.array([0, 0, -1.]))
    assert ld.state == LandedState.IN_AIR and ld.took_off


def _in_air() -> LandDetector:
    ld = LandDetector(ParamStore())
    ld.on_arm()
    ld.state = LandedState.IN_AIR
    return ld


def test_hovering_is_not_landed_but_low_thrust_and_still_for_one_second_is():
    ld = _in_air()
    hover = ld.params["MPC_THR_HOVER"]
    t, landed = _run(ld, 0.0, 5.0, thrust=hover)
    assert landed == [] and ld.state == LandedState.IN_AIR  # still, but at hover thrust
    t, landed = _run(ld, t, 1.5, thrust=ld.params["MPC_THR_MIN"])
    assert len(landed) == 1 and ld.state == LandedState.ON_GROUND
    assert 1.0 < landed[0] - 5.0 <= 1.0 + 2 * DT  # after GROUND_CONTACT_S of contact
    assert ld.landed_since == landed[0]


def test_motion_resets_the_ground_contact_timer():
    ld = _in_air()
    thr = ld.params["MPC_THR_MIN"]
    t, _ = _run(ld, 0.0, 0.8, thrust=thr)
    t, _ = _run(ld, t, 0.05, thrust=thr, velocity=np.array([0.0, 0.0, 0.5]))  # a bounce
    t, landed = _run(ld, t, 0.9, thrust=thr)
    assert landed == [] and ld.state == LandedState.IN_AIR
    _, landed = _run(ld, t, 0.2, thrust=thr)
    assert landed and ld.state == LandedState.ON_GROUND


def test_auto_land_counts_as_ground_contact_at_any_thrust_once_still():
    ld = _in_air()
    ld.state = LandedState.LANDING
    _, landed = _run(ld, 0.0, 1.2, nav_state=NavState.AUTO_LAND, thrust=0.5)
    assert landed and ld.state == LandedState.ON_GROUND


def test_open_loop_descent_lands_when_the_dead_reckoned_vz_stops_changing():
    ld = _in_air()
    ld.state = LandedState.LANDING
    thrust = 0.9 * ld.params["MPC_THR_HOVER"]
    t = 0.0
    for k in range(300):  # 3 s of a descent that keeps accelerating (0.08 m/s²): in the air
        t += DT
        vz = 0.5 + 0.08 * k * DT
        assert not ld.update(t, np.zeros(3), np.array([0.0, 0.0, vz]), False, 0.0,
                             NavState.DESCEND, thrust, False)
    assert ld.state == LandedState.LANDING
    # on the ground the biased dead-reckoned vz stays near 0.6 m/s (|vz| > 0.25: not "still")
    _, landed = _run(ld, t, 5.0, velocity=np.array([0.0, 0.0, 0.6]), velocity_valid=False,
                     nav_state=NavState.DESCEND, thrust=thrust)
    assert len(landed) == 1 and ld.state == LandedState.ON_GROUND


def test_arm_and_disarm_reset_the_state():
    ld = _in_air()
    ld.took_off = True
    ld.on_disarm()
    assert ld.state == LandedState.ON_GROUND and ld.took_off
    ld.on_arm()
    assert ld.state == LandedState.ON_GROUND and not ld.took_off

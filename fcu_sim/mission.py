"""AUTO.MISSION: the mission as steps in local NED and the executor that flies them (pure).

The MAVLink side (:mod:`fcu_sim.mavlink.mission_protocol`) turns MISSION_ITEM_INTs into
:class:`Step` (positions already in local NED); the commander asks
:meth:`MissionExecutor.target` every position-loop tick in AUTO.MISSION and flies the
answer with the auto modes' moving set-point. As PX4's navigator (``mission_block.cpp``):

* NAV_WAYPOINT is reached when the horizontal distance is within its acceptance radius
  (param2; ``NAV_ACC_RAD`` if not > 0) and the vertical within ``NAV_MC_ALT_RAD``, then
  it holds param1 seconds; NAV_LOITER_TIME holds param1 seconds at its position;
* NAV_TAKEOFF climbs at the current horizontal position (raised to ``MIS_TAKEOFF_ALT``);
* NAV_LAND flies to its position (NaN keeps the current one) and lands, in AUTO.MISSION;
* NAV_RETURN_TO_LAUNCH hands over to AUTO.RTL (not reported reached, as PX4);
  DO_CHANGE_SPEED sets the cruise speed;
* starting on the ground inserts a take-off to ``MIS_TAKEOFF_ALT``; after the last item
  the vehicle holds there (AUTO.LOITER).

Each reached item is queued in :attr:`MissionExecutor.reached` (MISSION_ITEM_REACHED).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF = 16, 17, 19, 20, 21, 22
CHANGE_SPEED = 178
NAV_COMMANDS = (WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF)
MISSION_COMMANDS = NAV_COMMANDS + (CHANGE_SPEED,)


@dataclass(frozen=True)
class Step:
    """One mission item in local NED. ``position`` NaN components keep the current one."""

    seq: int
    command: int
    position: np.ndarray
    yaw: float = math.nan  # rad
    acceptance: float = 0.0  # m; <= 0: NAV_ACC_RAD
    hold: float = 0.0  # s
    speed: float = math.nan  # m/s (DO_CHANGE_SPEED)
    relative: bool = False  # position[2] is the NED offset from home (relative altitude)


@dataclass
class Directive:
    """What the commander should do now: ``fly`` to ``target`` (``land`` there at the
    end), hand over to ``rtl``, or ``hold`` (the mission is over)."""

    kind: str  # "fly" | "land" | "rtl" | "hold"
    target: np.ndarray | None = None
    yaw: float = math.nan
    cruise: float = math.nan


class MissionExecutor:
    """Walks the steps of one mission; ``current`` is the MISSION_CURRENT seq."""

    def __init__(self, steps: list[Step]):
        self.steps = steps
        self.current = 0
        self.reached: deque[int] = deque(maxlen=256)
        self.cruise = math.nan
        self._hold_since = math.nan
        self._target: np.ndarray | None = None
        self._takeoff_first: np.ndarray | None = None
        self.finished = False

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: the next item to fly (False if out of range)."""
        if not 0 <= seq < len(self.steps):
            return False
        self.current, self.finished = seq, False
        self._target, self._hold_since = None, math.nan
        return True

    def start(self, position: np.ndarray, landed: bool, home_z: float,
              takeoff_alt: float) -> None:
        """Entering AUTO.MISSION at ``position``; on the ground climb first (PX4)."""
        self._target, self._hold_since = None, math.nan
        if self.finished:
            self.set_current(0)
        first = self.steps[self.current].command if self.steps else None
        self._takeoff_first = None
        if landed and first != TAKEOFF:
            self._takeoff_first = np.array([position[0], position[1], home_z - takeoff_alt])

    def target(self, t: float, position: np.ndarray, params, home_z: float) -> Directive:
        """The directive for this tick (``params``: NAV_ACC_RAD, NAV_MC_ALT_RAD,
        MIS_TAKEOFF_ALT)."""
        if self._takeoff_first is not None:
            if abs(position[2] - self._takeoff_first[2]) < params["NAV_MC_ALT_RAD"]:
                self._takeoff_first = None
            else:
                return Directive("fly", self._takeoff_first, cruise=self.cruise)
        while self.current < len(self.steps):
            step = self.steps[self.current]
            if step.command == CHANGE_SPEED:
                if math.isfinite(step.speed) and step.speed > 0:
                    self.cruise = step.speed
                self.advance()
                continue
            if step.command == RTL:  # handed over to AUTO.RTL, never reported reached (as
                self.advance(report=False)  # PX4 v1.14; MAVSDK accepts both)
                return Directive("rtl")
            if self._target is None:
                self._target = self._resolve(step, position, params, home_z)
            if step.command == LAND:
                done_xy = np.linalg.norm(position[:2] - self._target[:2]) < \
                    self._radius(step, params)
                return Directive("land" if done_xy else "fly", self._target, step.yaw,
                                 self.cruise)
            if step.command == LOITER_UNLIM or not self._arrived(step, position, params, t):
                return Directive("fly", self._target, step.yaw, self.cruise)
            self.advance()
        self.finished = True
        return Directive("hold")

    # ---- internals --------------------------------------------------------------------
    def _resolve(self, step: Step, position, params, home_z: float) -> np.ndarray:
        tgt = np.where(np.isfinite(step.position), step.position, position)
        if step.relative and math.isfinite(step.position[2]):
            tgt[2] = home_z + step.position[2]
        if step.command == TAKEOFF:
            tgt[:2] = position[:2]
            tgt[2] = min(tgt[2], home_z - params["MIS_TAKEOFF_ALT"])
        if step.command == LAND:
            tgt[2] = position[2]
        return tgt

    @staticmethod
    def _radius(step: Step, params) -> float:
        return step.acceptance if step.acceptance > 0 else float(params["NAV_ACC_RAD"])

    def _arrived(self, step: Step, position, params, t: float) -> bool:
        dxy = float(np.linalg.norm(position[:2] - self._target[:2]))
        dz = abs(float(position[2] - self._target[2]))
        if step.command == TAKEOFF:
            inside = dz < params["NAV_MC_ALT_RAD"]
        else:
            inside = dxy <= self._radius(step, params) and dz <= params["NAV_MC_ALT_RAD"]
        if not inside and math.isnan(self._hold_since):
            return False
        if math.isnan(self._hold_since):
            self._hold_since = t
        return t - self._hold_since >= step.hold

    def advance(self, report: bool = True) -> None:
        """The current item is done: queue its MISSION_ITEM_REACHED, go to the next."""
        if report:
            self.reached.append(self.steps[self.current].seq)
        self.current += 1
        # every item executed (the last one handed over to RTL or landing): COMPLETE, which
        # is what MAVSDK's is_mission_finished waits for once MISSION_CURRENT has a state
        self.finished = self.current >= len(self.steps)
        self._target, self._hold_since = None, math.nan

"""Land detector: MAV_LANDED_STATE from the estimate, the thrust and the flight mode.

PX4's ``land_detector`` module (``MulticopterLandDetector``) in the terms the commander
needs (``docs/fcu_sim.md``, "Failsafes"): ON_GROUND -> TAKEOFF when the commander wants to
climb, TAKEOFF -> IN_AIR above ``TAKEOFF_HEIGHT`` over home, and back to ON_GROUND after
``GROUND_CONTACT_S`` of ground contact. Clock-free: sim time ``t`` comes in every call.
"""

from __future__ import annotations

import math

import numpy as np

from learnfly.px4 import LandedState, NavState, ParamStore


class LandDetector:
    """The landed state of one vehicle; :meth:`update` once per position-loop tick.

    Parameters
    ----------
    params : ParamStore
        Live PX4 parameters (``MPC_THR_HOVER``, ``MPC_THR_MIN``).
    """

    TAKEOFF_HEIGHT = 0.3  # m above home: TAKEOFF -> IN_AIR
    GROUND_CONTACT_S = 1.0  # s of ground contact before ON_GROUND
    STILL_VZ = 0.25  # m/s: |vz| below this is "no vertical motion"
    STILL_VXY = 0.5  # m/s: horizontal speed below this is "no horizontal motion"
    DESCEND_STEADY_DVZ = 0.03  # m/s: vz change over DESCEND_WINDOW below this = on the ground
    DESCEND_WINDOW = 1.5  # s

    def __init__(self, params: ParamStore):
        self.params = params
        self.state = LandedState.ON_GROUND
        self.took_off = False  # reached IN_AIR since the last arming
        self.landed_since = -math.inf  # sim time of the last landing detection
        self._contact_since = -math.inf
        self._vz_window = (-math.inf, 0.0)
        self._vz_was_steady = False
        self._thr_version = -1  # ParamStore.version of _thr_low
        self._thr_low = 0.0

    def on_arm(self) -> None:
        """Armed: on the ground, not yet taken off."""
        self.state = LandedState.ON_GROUND
        self.took_off = False

    def on_disarm(self) -> None:
        """Disarmed: on the ground by definition."""
        self.state = LandedState.ON_GROUND

    def update(self, t: float, position: np.ndarray, velocity: np.ndarray,
               velocity_valid: bool, home_down: float, nav_state: NavState, thrust: float,
               wants_takeoff: bool) -> bool:
        """Advance the landed state by one tick.

        Parameters
        ----------
        t : float
            Sim time, s.
        position, velocity : numpy.ndarray
            Estimated position (NED, m) and velocity (NED, m/s).
        velocity_valid : bool
            Whether the estimated velocity is valid (dead-reckoning otherwise).
        home_down : float
            Down coordinate of home, m (the height is ``home_down - position[2]``).
        nav_state : NavState
            The commander's current mode.
        thrust : float
            The last normalised collective thrust set-point (0..1).
        wants_takeoff : bool
            Whether the commander's set-point asks to leave the ground.

        Returns
        -------
        bool
            True on the tick a landing is detected (IN_AIR / LANDING -> ON_GROUND).
        """
        if self.state == LandedState.ON_GROUND:
            if wants_takeoff:
                self.state = LandedState.TAKEOFF
                self.landed_since = -math.inf
            return False
        if self.state == LandedState.TAKEOFF and home_down - position[2] > self.TAKEOFF_HEIGHT:
            self.state = LandedState.IN_AIR
            self.took_off = True
        # ground contact: low thrust, or no vertical motion although a descent is commanded
        # (the steady tick in the air, neither, stops here)
        if not (thrust < self._low_thrust() or nav_state in _DESCENDING) or \
                not self._still(t, velocity, velocity_valid, nav_state):
            self._contact_since = -math.inf
            return False
        if self._contact_since == -math.inf:
            self._contact_since = t
        if t - self._contact_since <= self.GROUND_CONTACT_S:
            return False
        self.state = LandedState.ON_GROUND
        self.landed_since = t
        self._contact_since = -math.inf
        return True

    def _low_thrust(self) -> float:
        """The thrust below which the vehicle may rest on the ground: 30 % of the way from
        ``MPC_THR_MIN`` to ``MPC_THR_HOVER`` (recomputed when a parameter changes)."""
        if self._thr_version != self.params.version:
            hover, thr_min = self.params["MPC_THR_HOVER"], self.params["MPC_THR_MIN"]
            self._thr_low = thr_min + 0.3 * (hover - thr_min)
            self._thr_version = self.params.version
        return self._thr_low

    def _still(self, t: float, velocity: np.ndarray, velocity_valid: bool,
               nav_state: NavState) -> bool:
        """No motion: |vz| and the horizontal speed below ``STILL_VZ`` / ``STILL_VXY``, or
        in an open-loop descent without a valid velocity a steady vz (:meth:`_vz_steady`)."""
        if nav_state == NavState.DESCEND and not velocity_valid:
            return self._vz_steady(t, float(velocity[2]))
        vx, vy = float(velocity[0]), float(velocity[1])
        return abs(velocity[2]) < self.STILL_VZ and math.sqrt(vx * vx + vy * vy) < \
            self.STILL_VXY

    def _vz_steady(self, t: float, vz: float) -> bool:
        """Ground contact in an open-loop descent without a valid velocity: the
        dead-reckoned vertical velocity is biased after the impact, but it stops changing.
        In the air at 0.9 × hover thrust the vehicle keeps accelerating downwards (antx from
        4 m: still 0.08 m/s² at touchdown, 0.12 m/s over the window), on the ground the
        dead-reckoned vz drifts by ~0.01 m/s per s; so a change below
        ``DESCEND_STEADY_DVZ`` over ``DESCEND_WINDOW`` means ground contact. (From much
        higher, near the terminal speed, this would need a longer window.)"""
        t0, vz0 = self._vz_window
        if t - t0 > 2 * self.DESCEND_WINDOW:  # first call of this descent: open a window
            self._vz_window = (t, vz)
            self._vz_was_steady = False
            return False
        if t - t0 < self.DESCEND_WINDOW:
            return self._vz_was_steady
        self._vz_was_steady = abs(vz - vz0) < self.DESCEND_STEADY_DVZ
        self._vz_window = (t, vz)
        return self._vz_was_steady


_DESCENDING = (NavState.AUTO_LAND, NavState.DESCEND)  # modes that command a descent

"""The set-point of PX4's auto modes (take-off, hold, return): a position set-point that
moves towards the target with a trapezoidal speed profile, as PX4's ``FlightTaskAuto``
does (cruise / take-off speed, braking at ``MPC_ACC_HOR`` horizontally and
``Z_BRAKE_ACC`` vertically). Pure: the commander keeps the moving set-point.
"""

from __future__ import annotations

import math

import numpy as np

from fcu_sim.control.position import TrajectorySetpoint
from learnfly.px4 import ParamStore

Z_BRAKE_ACC = 0.7  # m/s²: vertical braking of the auto set-point (smooth take-off)


def auto_step(sp_pos: np.ndarray, target: np.ndarray, yaw: float, params: ParamStore,
              dt: float, cruise: float = math.nan) -> TrajectorySetpoint:
    """One step of the moving set-point from ``sp_pos`` towards ``target``.

    Parameters
    ----------
    sp_pos, target : numpy.ndarray
        The current moving set-point and the target, NED m.
    yaw : float
        Yaw set-point, rad (NaN: not set).
    params : ParamStore
        ``MPC_ACC_HOR``, ``MPC_XY_CRUISE``, ``MPC_TKO_SPEED``, ``MPC_Z_VEL_MAX_DN``.
    dt : float
        Step, s (the position-loop period).
    cruise : float
        Horizontal cruise speed, m/s (a mission's DO_CHANGE_SPEED); NaN: ``MPC_XY_CRUISE``.
        Either is capped at ``MPC_XY_VEL_MAX``.

    Returns
    -------
    TrajectorySetpoint
        The new position set-point with the step's velocity as feed-forward; its
        ``position`` is the next ``sp_pos``.
    """
    delta = target - sp_pos
    acc = params["MPC_ACC_HOR"]
    step = np.zeros(3)
    dxy = float(np.linalg.norm(delta[:2]))
    if dxy > 1e-9:
        v = cruise if math.isfinite(cruise) and cruise > 0 else params["MPC_XY_CRUISE"]
        speed = min(v, params["MPC_XY_VEL_MAX"], math.sqrt(2.0 * acc * dxy))
        step[:2] = delta[:2] / dxy * min(dxy, speed * dt)
    vz_max = params["MPC_TKO_SPEED"] if delta[2] < 0 else params["MPC_Z_VEL_MAX_DN"]
    vz = min(vz_max, math.sqrt(2.0 * Z_BRAKE_ACC * abs(delta[2])))
    step[2] = math.copysign(min(abs(delta[2]), vz * dt), delta[2])
    sp = TrajectorySetpoint.hold(sp_pos + step, yaw)
    sp.velocity = step / dt
    return sp

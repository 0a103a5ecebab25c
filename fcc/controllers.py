"""The position controller the FCC runs (``controller: px4 | mrac | mrac-hedging | l1``).

* ``px4`` -- the stock cascade in the FCU: the FCC sends position set-points (20 Hz);
* ``l1`` -- L1 augmentation of the PX4 position loop (§10.4.1, :mod:`fcc.adaptive.l1`):
  position + velocity + acceleration set-points at ``control_rate_hz``;
* ``mrac`` / ``mrac-hedging`` -- the Ch. 2 architecture (:mod:`fcc.adaptive.cascade`):
  attitude + normalised thrust set-points (SET_ATTITUDE_TARGET) at ``control_rate_hz``.

A controller that reports ``ok = False`` (NaN, estimate lost, diverging error) makes the
FCC fall back to ``px4`` at the current position, and say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fcc.actions import AttitudeSetpoint, PositionSetpoint
from fcc.adaptive.cascade import AdaptivePositionController, CascadeDesign, VehicleState
from fcc.adaptive.l1 import L1Augmentation, L1Design
from fcc.adaptive.mrac import MracDesign
from learnfly.vehicle import load_description

NAMES = ("px4", "mrac", "mrac-hedging", "l1")


@dataclass(frozen=True)
class VehicleModel:
    """What the FCC believes of its vehicle (from the vehicle file)."""

    mass: float
    hover_thrust: float
    px4: dict[str, float]
    setpoint_delay: float

    @staticmethod
    def load(vehicle: str, profile: str | None = None) -> VehicleModel:
        v = load_description(vehicle, profile)
        store = v.param_store()
        return VehicleModel(v.body.mass, float(store["MPC_THR_HOVER"]), store.snapshot(),
                            v.setpoint_link.delay)


class Controller:
    """One selected controller; ``command`` returns the set-point action to send."""

    def __init__(self, name: str, model: VehicleModel):
        if name not in NAMES:
            raise ValueError(f"controller {name!r}: must be one of {', '.join(NAMES)}")
        self.name = name
        self.model = model
        self.core: Any = None
        if name == "l1":
            self.core = L1Augmentation(L1Design.from_params(model.px4,
                                                            delay=model.setpoint_delay))
        elif name.startswith("mrac"):
            mrac = MracDesign(omega_n=4.0, zeta=0.7, bounds=(1.8, 0.65),
                              gamma=300.0 if name == "mrac-hedging" else 100.0,
                              hedging=name == "mrac-hedging")
            self.core = AdaptivePositionController(CascadeDesign(
                mrac=mrac, mass=model.mass, hover_thrust=model.hover_thrust))
        self._engaged = False

    @property
    def high_rate(self) -> bool:
        return self.name != "px4"

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray, yaw: float
                ) -> tuple[PositionSetpoint | AttitudeSetpoint, bool, str]:
        """``(set-point, ok, reason)`` for the position reference ``p_d`` (NED) and ``yaw``
        [rad]; ``ok = False`` asks the FCC to fall back to ``px4`` (``reason`` says why)."""
        if self.name == "px4" or state is None:
            return PositionSetpoint(p_d, yaw=yaw), self.name == "px4", \
                "no state" if state is None else ""
        if self.name == "l1":
            cmd = self.core.update(t, state, p_d, np.zeros(3), np.zeros(3))
            return PositionSetpoint(cmd.position, cmd.velocity, cmd.acceleration, yaw), \
                cmd.ok, cmd.reason
        if not self._engaged:
            self.core.engage(state)
            self._engaged = True
        cmd = self.core.update(t, state, p_d, yaw)
        return AttitudeSetpoint(cmd.q_d, cmd.thrust), cmd.ok, cmd.reason

    def status(self) -> dict[str, Any]:
        out: dict[str, Any] = {"controller": self.name}
        if self.core is not None:
            out["internals"] = _plain(self.core.status())
        return out


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value

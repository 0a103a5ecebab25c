"""The position controller the FCC runs (``controller: px4 | mrac | mrac-hedging | l1``).

* ``px4`` -- the stock cascade in the FCU: the FCC sends position set-points (20 Hz);
* ``l1`` -- L1 augmentation of the PX4 position loop (§10.4.1, :mod:`fcc.adaptive.l1`):
  position + velocity + acceleration set-points at ``control_rate_hz``;
* ``mrac`` / ``mrac-hedging`` -- the Ch. 2 architecture (:mod:`fcc.adaptive.cascade`):
  attitude + normalised thrust set-points (SET_ATTITUDE_TARGET) at ``control_rate_hz``.

A controller that reports ``ok = False`` (NaN, estimate lost, diverging error) makes the
FCC fall back to ``px4`` at the current position, and say so.

Plug-ins: any package may add a controller through the entry-point group
``learnfly.controllers`` (``name = "pkg.module:factory"``, :mod:`learnfly.plugins`):
``factory(model: VehicleModel)`` returns a :class:`PositionController`. :data:`NAMES` holds
the names found when this module was imported; docs/extending.md has a worked example.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fcc.actions import AttitudeSetpoint, PositionSetpoint
from fcc.adaptive.cascade import AdaptivePositionController, CascadeDesign, VehicleState
from fcc.adaptive.l1 import L1Augmentation, L1Design
from fcc.adaptive.mrac import MracDesign
from learnfly import plugins
from learnfly.vehicle import load_description

NAMES = plugins.controller_names()  # built-ins, then the installed plug-ins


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


Command = tuple[PositionSetpoint | AttitudeSetpoint, bool, str]


@runtime_checkable
class PositionController(Protocol):
    """What the FCC asks of a position controller (built-in or plug-in).

    ``high_rate``: True to be called at the FCC's ``control_rate_hz`` (an adaptive loop),
    False for the 20 Hz set-point stream. ``command(t, state, p_d, yaw)`` gets sim time
    ``t`` [s], the vehicle state (:class:`fcc.adaptive.cascade.VehicleState`: NED position,
    velocity, quaternion [w, x, y, z], body rates; None before the FCU reported one), the
    position reference ``p_d`` (NED, m) and ``yaw`` [rad], and returns ``(set-point, ok,
    reason)``: a :class:`fcc.actions.PositionSetpoint` or :class:`fcc.actions.AttitudeSetpoint`
    to send, and ``ok = False`` (with ``reason``) to make the FCC fall back to ``px4`` hold.
    ``status()`` returns its internals (JSON-able; logged in ``/fcc/<veh>/status``) or
    None.
    """

    high_rate: bool

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray,
                yaw: float) -> Command: ...

    def status(self) -> dict[str, Any] | None: ...


ControllerFactory = Callable[[VehicleModel], PositionController]


class Px4Position:
    """``px4``: the FCU's own cascade; the FCC sends position set-points."""

    high_rate = False

    def __init__(self, model: VehicleModel):
        self.model = model

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray,
                yaw: float) -> Command:
        return PositionSetpoint(p_d, yaw=yaw), True, ""

    def status(self) -> None:
        return None


class L1Position:
    """``l1``: L1 augmentation of the PX4 position loop (§10.4.1)."""

    high_rate = True

    def __init__(self, model: VehicleModel):
        self.core = L1Augmentation(L1Design.from_params(model.px4, delay=model.setpoint_delay))

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray,
                yaw: float) -> Command:
        if state is None:
            return PositionSetpoint(p_d, yaw=yaw), False, "no state"
        cmd = self.core.update(t, state, p_d, np.zeros(3), np.zeros(3))
        return PositionSetpoint(cmd.position, cmd.velocity, cmd.acceleration, yaw), \
            cmd.ok, cmd.reason

    def status(self) -> dict[str, Any]:
        return self.core.status()


class MracPosition:
    """``mrac`` / ``mrac-hedging``: the Ch. 2 cascade, attitude + thrust set-points."""

    high_rate = True

    def __init__(self, model: VehicleModel, hedging: bool = False):
        mrac = MracDesign(omega_n=4.0, zeta=0.7, bounds=(1.8, 0.65),
                          gamma=300.0 if hedging else 100.0, hedging=hedging)
        self.core = AdaptivePositionController(CascadeDesign(
            mrac=mrac, mass=model.mass, hover_thrust=model.hover_thrust))
        self._engaged = False

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray,
                yaw: float) -> Command:
        if state is None:
            return PositionSetpoint(p_d, yaw=yaw), False, "no state"
        if not self._engaged:
            self.core.engage(state)
            self._engaged = True
        cmd = self.core.update(t, state, p_d, yaw)
        return AttitudeSetpoint(cmd.q_d, cmd.thrust), cmd.ok, cmd.reason

    def status(self) -> dict[str, Any]:
        return self.core.status()


def mrac_hedging(model: VehicleModel) -> MracPosition:
    return MracPosition(model, hedging=True)


BUILTIN: dict[str, ControllerFactory] = {"px4": Px4Position, "mrac": MracPosition,
                                         "mrac-hedging": mrac_hedging, "l1": L1Position}


def factory(name: str) -> ControllerFactory:
    """The factory of controller ``name``: a built-in, else the ``learnfly.controllers``
    entry point (``ValueError`` naming the known ones)."""
    if name in BUILTIN:
        return BUILTIN[name]
    if name not in plugins.entry_points(plugins.CONTROLLER_GROUP):
        raise ValueError(f"controller {name!r}: must be one of "
                         f"{', '.join(plugins.controller_names())}")
    return plugins.load(plugins.CONTROLLER_GROUP, name)


class Controller:
    """One selected controller; ``command`` returns the set-point action to send."""

    def __init__(self, name: str, model: VehicleModel):
        self.name = name
        self.model = model
        self.core: PositionController = factory(name)(model)
        if not isinstance(self.core, PositionController):
            raise ValueError(f"controller {name!r}: {type(self.core).__name__} lacks "
                             "high_rate, command() or status() (fcc.controllers."
                             "PositionController)")

    @property
    def high_rate(self) -> bool:
        return bool(self.core.high_rate)

    def command(self, t: float, state: VehicleState | None, p_d: np.ndarray,
                yaw: float) -> Command:
        """``(set-point, ok, reason)`` for the position reference ``p_d`` (NED) and ``yaw``
        [rad]; ``ok = False`` asks the FCC to fall back to ``px4`` (``reason`` says why)."""
        action, ok, reason = self.core.command(t, state, np.asarray(p_d, float), yaw)
        if not isinstance(action, PositionSetpoint | AttitudeSetpoint):
            return PositionSetpoint(p_d, yaw=yaw), False, \
                f"{self.name} returned {type(action).__name__}, not a set-point"
        return action, bool(ok), str(reason)

    def status(self) -> dict[str, Any]:
        out: dict[str, Any] = {"controller": self.name}
        internals = self.core.status()
        if internals is not None:
            out["internals"] = _plain(internals)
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

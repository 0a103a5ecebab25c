"""PX4 names shared on the wire: flight modes, landed states, and the parameters.

* :class:`NavState` -- PX4's ``nav_state`` (the mode vocabulary of the whole arena: the
  autopilot, the FCC's status and the GCS all use these names);
* :class:`LandedState` -- ``MAV_LANDED_STATE``;
* :data:`DECLARATIONS` and :class:`ParamStore` -- the PX4 parameters learnfly implements,
  declared once in ``px4_params.yaml`` (type, default, range, unit, meaning; PX4 style).
  A :class:`ParamStore` holds the live values of one vehicle; controllers read it and notice
  a change through :attr:`ParamStore.version`, so a PARAM_SET has effect on the next update.
* :data:`MAVSDK_FLIGHT_MODES` -- MAVSDK's ``Telemetry.FlightMode`` names as :class:`NavState`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from pathlib import Path

import yaml


class NavState(enum.IntEnum):
    """PX4 main modes (``custom_mode = main << 16 | sub << 24``) as (main, sub) pairs."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    ORBIT = 3_1  # POSCTL sub-mode 1 (PX4_CUSTOM_SUB_MODE_POSCTL_ORBIT), entered by DO_ORBIT
    AUTO_TAKEOFF = 4_2
    AUTO_LOITER = 4_3
    AUTO_MISSION = 4_4
    AUTO_RTL = 4_5
    AUTO_LAND = 4_6
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    DESCEND = 4_7  # failsafe open-loop descent (reported as AUTO.LAND)

    @property
    def main_sub(self) -> tuple[int, int]:
        v = int(self)
        if v == NavState.DESCEND:
            return 4, 6
        return (v // 10, v % 10) if v > 9 else (v, 0)

    @property
    def custom_mode(self) -> int:
        main, sub = self.main_sub
        return (main << 16) | (sub << 24)

    @staticmethod
    def from_main_sub(main: int, sub: int) -> NavState | None:
        for s in NavState:
            if s.main_sub == (main, sub) and s is not NavState.DESCEND:
                return s
        if main == 4 and sub == 0:
            return NavState.AUTO_MISSION
        return None


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


PARAM_TYPE_INT32 = 6  # MAV_PARAM_TYPE_INT32
PARAM_TYPE_REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class ParamDecl:
    name: str
    kind: str  # "INT32" | "REAL32"
    default: float
    min: float
    max: float
    unit: str
    meaning: str

    @property
    def mav_type(self) -> int:
        return PARAM_TYPE_INT32 if self.kind == "INT32" else PARAM_TYPE_REAL32


def _load_declarations() -> dict[str, ParamDecl]:
    raw = yaml.safe_load((Path(__file__).with_name("px4_params.yaml")).read_text())
    decls = {}
    for name, (kind, default, lo, hi, unit, meaning) in raw.items():
        decls[name] = ParamDecl(name, kind, float(default), float(lo), float(hi), str(unit),
                                str(meaning))
    return decls


DECLARATIONS: dict[str, ParamDecl] = _load_declarations()


class ParamError(ValueError):
    """An unknown parameter, or a value outside its declared range."""


class ParamStore:
    """Live PX4 parameter values of one vehicle, in declaration order (the PARAM index)."""

    def __init__(self, overrides: dict[str, float] | None = None, source: str = "params"):
        self._values = {name: d.default for name, d in DECLARATIONS.items()}
        self.names = list(DECLARATIONS)
        self.version = 0
        for name, value in (overrides or {}).items():
            self.set(name, value, source=source)

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def get(self, name: str) -> float:
        return self._values[name]

    def set(self, name: str, value: float, source: str = "PARAM_SET") -> float:
        """Store ``value`` (checked against the declaration); returns the stored value."""
        decl = DECLARATIONS.get(name)
        if decl is None:
            raise ParamError(f"{source}: unknown parameter {name!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParamError(f"{source}: {name} = {value}, must be finite")
        if decl.kind == "INT32":
            if value != int(value):
                raise ParamError(f"{source}: {name} = {value:g}, must be an integer")
        if value < decl.min or value > decl.max:
            raise ParamError(
                f"{source}: {name} = {value:g}, must be in [{decl.min:g}, {decl.max:g}] {decl.unit}"
            )
        self._values[name] = value
        self.version += 1
        return value

    def items(self):
        return self._values.items()

    def snapshot(self) -> dict[str, float]:
        return dict(self._values)


# MAVSDK's Telemetry.FlightMode names (decoded from PX4's custom_mode) as PX4 nav states
MAVSDK_FLIGHT_MODES: dict[str, NavState] = {
    "MANUAL": NavState.MANUAL, "ALTCTL": NavState.ALTCTL, "POSCTL": NavState.POSCTL,
    "TAKEOFF": NavState.AUTO_TAKEOFF, "HOLD": NavState.AUTO_LOITER,
    "MISSION": NavState.AUTO_MISSION, "RETURN_TO_LAUNCH": NavState.AUTO_RTL,
    "LAND": NavState.AUTO_LAND, "ACRO": NavState.ACRO, "OFFBOARD": NavState.OFFBOARD,
    "STABILIZED": NavState.STABILIZED,
}


def nav_state_name(mavsdk_flight_mode: str) -> str:
    """The :class:`NavState` name of a MAVSDK flight mode name (``"UNKNOWN"`` otherwise)."""
    state = MAVSDK_FLIGHT_MODES.get(mavsdk_flight_mode)
    return state.name if state is not None else "UNKNOWN"

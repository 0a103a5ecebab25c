"""PX4-named parameters with declared type, range and meaning, changeable at run time.

The declarations live in ``params.yaml`` beside this module (PX4 style). A
:class:`ParamStore` holds the live values of one vehicle; controllers read it and notice a
change through :attr:`ParamStore.version`, so a PARAM_SET has effect on the next update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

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
    raw = yaml.safe_load((Path(__file__).with_name("params.yaml")).read_text())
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

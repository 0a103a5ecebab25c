"""Validated YAML configuration.

Every config (vehicles, arenas, missions) is YAML loaded into plain data and checked here,
so that a mistake is reported once, at load time, with the file, the field, the value and
the rule that it breaks (``missions/eight.yaml: learning.t_ilc = -0.05, must be > 0``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""

    def __init__(self, source: str, field: str, message: str):
        self.source = source
        self.field = field
        super().__init__(f"{source}: {field} {message}" if field else f"{source}: {message}")


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path``; raise :class:`ConfigError` if unreadable."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), "", f"is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", "must contain a mapping at the top level")
    return data


class Section:
    """A view on one mapping of a config that remembers where it came from.

    ``Section(data, "vehicles/antx.yaml", "rotors")`` gives values with
    :meth:`number`, :meth:`integer`, :meth:`text`, :meth:`section` and reports unknown keys
    with :meth:`finish`.
    """

    def __init__(self, data: Mapping[str, Any], source: str, prefix: str = ""):
        if not isinstance(data, Mapping):
            raise ConfigError(source, prefix or "<top>", f"must be a mapping, got {data!r}")
        self.data = data
        self.source = source
        self.prefix = prefix
        self._used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self.source, self._name(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.error(key, "is missing")
            return default
        return self.data[key]

    def number(
        self,
        key: str,
        default: float | None = ...,  # type: ignore[assignment]
        *,
        min: float = -math.inf,  # noqa: A002 - reads as the rule
        max: float = math.inf,  # noqa: A002
        min_exclusive: bool = False,
    ) -> float:
        """A finite real in ``[min, max]`` (``(min, max]`` with ``min_exclusive``)."""
        value = self.raw(key, default)
        if value is None and default is None:
            return None  # type: ignore[return-value]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"= {value!r}, must be a number")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, f"= {value}, must be finite")
        low_bad = value <= min if min_exclusive else value < min
        if low_bad or value > max:
            low = "(" if min_exclusive else "["
            raise self.error(key, f"= {value:g}, must be in {low}{min:g}, {max:g}]")
        return value

    def integer(
        self,
        key: str,
        default: int = ...,  # type: ignore[assignment]
        *,
        min: int = -(2**63),  # noqa: A002
        max: int = 2**63,  # noqa: A002
    ) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"= {value!r}, must be an integer")
        if value < min or value > max:
            raise self.error(key, f"= {value}, must be in [{min}, {max}]")
        return value

    def boolean(self, key: str, default: bool = ...) -> bool:  # type: ignore[assignment]
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"= {value!r}, must be true or false")
        return value

    def text(
        self,
        key: str,
        default: str = ...,  # type: ignore[assignment]
        *,
        choices: Iterable[str] | None = None,
    ) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"= {value!r}, must be a string")
        if choices is not None and value not in (allowed := list(choices)):
            raise self.error(key, f"= {value!r}, must be one of {', '.join(allowed)}")
        return value

    def vector(self, key: str, length: int, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        ok = isinstance(value, list | tuple) and len(value) == length
        if ok:
            ok = all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if not ok or not all(math.isfinite(float(v)) for v in value):
            raise self.error(key, f"= {value!r}, must be a list of {length} finite numbers")
        return tuple(float(v) for v in value)

    def section(
        self,
        key: str,
        default: Mapping[str, Any] | None = ...,  # type: ignore[assignment]
    ) -> Section:
        value = self.raw(key, default)
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a mapping, got {value!r}")
        return Section(value, self.source, self._name(key))

    def finish(self) -> None:
        """Raise on keys that were never read: a typo must not pass silently."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            allowed = ", ".join(sorted(self._used)) or "none"
            raise self.error(str(unknown[0]), f"is not a known field (known here: {allowed})")

"""Validated YAML configuration.

Every config (vehicles, arenas, missions) is YAML loaded into plain data and checked here,
so that a mistake is reported once, at load time, with the file, the field, the value and
the rule that it breaks (``missions/eight.yaml: learning.t_ilc = -0.05, must be > 0``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

MAX_FILE_BYTES = 1 << 20  # a config file is read whole: 1 MiB is 100x the largest one
MAX_DEPTH = 16  # nesting of mappings and lists (missions use 3)
MAX_TEXT = 4096  # characters of one string value
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""

    def __init__(self, source: str, field: str, message: str):
        self.source = source
        self.field = field
        self.errors: list[ConfigError] = [self]
        super().__init__(f"{source}: {field} {message}" if field else f"{source}: {message}")


class MultiConfigError(ConfigError):
    """Every error found in one file (``errors``), reported at once."""

    def __init__(self, source: str, errors: list[ConfigError]):
        lines = "\n  ".join(str(e) for e in errors)
        super().__init__(source, "", f"{len(errors)} errors:\n  {lines}")
        self.errors = list(errors)


def raise_all(source: str, errors: list[ConfigError]) -> None:
    """Raise the one error, or :class:`MultiConfigError` for several; nothing if none."""
    flat = [e for err in errors for e in err.errors]
    if len(flat) == 1:
        raise flat[0]
    if flat:
        raise MultiConfigError(source, flat)


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader without aliases (no expansion bombs) and with a depth limit."""

    def compose_node(self, parent, index):  # noqa: ANN001 - PyYAML's signature
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"uses the alias *{event.anchor} (aliases are not allowed)",
                event.start_mark)
        self._depth = getattr(self, "_depth", 0) + 1
        if self._depth > MAX_DEPTH:
            raise yaml.composer.ComposerError(
                None, None, f"nests deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _check_plain(value: Any, where: str) -> str | None:
    """Why ``value`` is not plain config data (str keys; text, numbers, lists), or None."""
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                return f"{where or '<top>'} has the key {k!r}: keys must be text"
            why = _check_plain(v, f"{where}.{k}" if where else k)
            if why:
                return why
        return None
    if isinstance(value, list):
        for i, v in enumerate(value):
            if why := _check_plain(v, f"{where}[{i}]"):
                return why
        return None
    if isinstance(value, str):
        if len(value) > MAX_TEXT or "\x00" in value:
            return f"{where} is text longer than {MAX_TEXT} characters or with a NUL"
        return None
    if value is None or isinstance(value, bool | int | float):
        return None
    return f"{where} = {str(value)[:40]!r} is a {type(value).__name__}: only text, numbers, " \
           "true/false, lists and mappings are allowed"


def read_text(path: str | Path, what: str = "file", max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path`` (at most ``max_bytes``); :class:`ConfigError` otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", f"{what} not found" if not path.exists()
                          else f"is not a {what} (a directory?)")
    size = path.stat().st_size
    if size > max_bytes:
        raise ConfigError(str(path), "", f"is {size} bytes, more than the {max_bytes} byte limit")
    raw = path.read_bytes()[: max_bytes + 1]
    if b"\x00" in raw:
        raise ConfigError(str(path), "", "is binary (contains NUL bytes), not text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "", f"is not UTF-8 text ({exc.reason} at byte "
                                         f"{exc.start})") from exc


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path``; raise :class:`ConfigError` if unreadable.

    Refused before or while parsing: files over :data:`MAX_FILE_BYTES`, binary or non-UTF-8
    content, aliases, nesting deeper than :data:`MAX_DEPTH`, non-text keys and tagged values
    (dates, binary, sets).
    """
    text = read_text(path)
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = exc.problem or exc.context or "invalid"
        raise ConfigError(str(path), "", f"is not valid YAML: {what}{where}") from exc
    except (yaml.YAMLError, ValueError, RecursionError, OverflowError) as exc:
        why = " ".join(str(exc).split())[:200]  # e.g. a 5000-digit integer
        raise ConfigError(str(path), "", f"is not valid YAML: {why}") from exc
    if not isinstance(data, dict):
        raise ConfigError(str(path), "", "must contain a mapping at the top level")
    if why := _check_plain(data, ""):
        raise ConfigError(str(path), "", why)
    return data


def _short(value: Any) -> str:
    """``repr(value)``, cut to 80 characters (a hostile value may be long)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else "<huge int>"
    return text if len(text) <= 80 else f"{text[:77]}..."


class Section:
    """A view on one mapping of a config that remembers where it came from.

    ``Section(data, "vehicles/antx.yaml", "rotors")`` gives values with
    :meth:`number`, :meth:`integer`, :meth:`text`, :meth:`section` and reports unknown keys
    with :meth:`finish`.
    """

    def __init__(self, data: Mapping[str, Any], source: str, prefix: str = "",
                 errors: list[ConfigError] | None = None):
        if not isinstance(data, Mapping):
            raise ConfigError(source, prefix or "<top>", f"must be a mapping, got {data!r}")
        self.data = data
        self.source = source
        self.prefix = prefix
        self.errors = errors  # collecting: a bad value with a default is noted, not raised
        self._used: set[str] = set()

    def _bad(self, key: str, message: str, default: Any) -> Any:
        """Note (collecting, and a default to go on with) or raise the error."""
        err = self.error(key, message)
        if self.errors is None or default is ...:
            raise err
        self.errors.append(err)
        return default

    @contextmanager
    def collect(self) -> Iterator[None]:
        """``with s.collect():`` a :class:`ConfigError` inside is noted and skipped."""
        try:
            yield
        except ConfigError as exc:
            if self.errors is None:
                raise
            self.errors.append(exc)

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
            return self._bad(key, f"= {_short(value)}, must be a number", default)
        try:
            value = float(value)
        except OverflowError:
            value = math.inf
        if not math.isfinite(value):
            return self._bad(key, f"= {value}, must be finite", default)
        low_bad = value <= min if min_exclusive else value < min
        if low_bad or value > max:
            low = "(" if min_exclusive else "["
            return self._bad(key, f"= {value:g}, must be in {low}{min:g}, {max:g}]", default)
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
            return self._bad(key, f"= {_short(value)}, must be an integer", default)
        if value < min or value > max:
            return self._bad(key, f"= {_short(value)}, must be in [{min}, {max}]", default)
        return value

    def boolean(self, key: str, default: bool = ...) -> bool:  # type: ignore[assignment]
        value = self.raw(key, default)
        if not isinstance(value, bool):
            return self._bad(key, f"= {value!r}, must be true or false", default)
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
            return self._bad(key, f"= {_short(value)}, must be a string", default)
        if choices is not None and value not in (allowed := list(choices)):
            return self._bad(key, f"= {_short(value)}, must be one of {', '.join(allowed)}",
                             default)
        return value

    def name(self, key: str, default: str = ...) -> str:  # type: ignore[assignment]
        """A name that is safe as a file name: ``[A-Za-z0-9][A-Za-z0-9_.-]{0,63}``."""
        value = self.text(key, default)
        if not NAME_PATTERN.fullmatch(value):
            return self._bad(key, f"= {value[:80]!r}, must be 1-64 letters, digits, '_', '.' or "
                                  "'-' starting with a letter or digit (no path separators)",
                             default)
        return value

    def vector(self, key: str, length: int, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        ok = isinstance(value, list | tuple) and len(value) == length
        if ok:
            ok = all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if ok:
            ok = all(math.isfinite(v) for v in value if isinstance(v, float)) and \
                all(abs(v) < 1e300 for v in value)
        if not ok:
            return self._bad(key, f"= {str(value)[:80]}, must be a list of {length} finite "
                                  "numbers", default)
        return tuple(float(v) for v in value)

    def section(
        self,
        key: str,
        default: Mapping[str, Any] | None = ...,  # type: ignore[assignment]
    ) -> Section:
        value = self.raw(key, default)
        if not isinstance(value, Mapping):
            value = self._bad(key, f"must be a mapping, got {str(value)[:80]}", default)
        return Section(value, self.source, self._name(key), self.errors)

    def finish(self) -> None:
        """Raise on keys that were never read: a typo must not pass silently."""
        unknown = sorted(set(self.data) - self._used, key=str)
        allowed = ", ".join(sorted(self._used)) or "none"
        for key in unknown:
            self._bad(str(key)[:80], f"is not a known field (known here: {allowed})",
                      None if self.errors is not None else ...)

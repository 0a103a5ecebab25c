"""A small JSON-schema validator for the log's own schemas, and a whole-log check.

Covers the keywords :mod:`gcs.flightlog.schemas` uses: ``type`` (one or a list),
``enum``, ``minimum``, ``properties``, ``required``, ``additionalProperties`` (bool or a
schema), ``items``, ``minItems``, ``maxItems``. Annotations (``title``, ``description``,
``$schema``) are ignored. ``integer`` means a JSON integer (``2``, not ``2.0``), as
``json.loads`` returns it; ``number`` excludes booleans.
"""

from __future__ import annotations

import json
from typing import Any

_TYPES = {
    "null": lambda v: v is None,
    "boolean": lambda v: isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "array": lambda v: isinstance(v, list),
    "object": lambda v: isinstance(v, dict),
}


def errors(schema: dict[str, Any], value: Any, path: str = "") -> list[str]:
    """Every violation of ``schema`` by ``value``, as ``"<path>: <what>"`` strings.

    Parameters
    ----------
    schema : a JSON schema using the keywords above.
    value : the decoded JSON value.
    path : where ``value`` sits (``"position[2]"``), for the messages.
    """
    where = path or "<root>"
    types = schema.get("type")
    if types is not None:
        names = types if isinstance(types, list) else [types]
        unknown = [n for n in names if n not in _TYPES]
        if unknown:
            raise ValueError(f"schema at {where}: type {unknown} not supported")
        if not any(_TYPES[n](value) for n in names):
            return [f"{where}: {value!r:.60} is not of type {' or '.join(names)}"]
    out: list[str] = []
    if "enum" in schema and value not in schema["enum"]:
        out.append(f"{where}: {value!r:.60} is not one of {schema['enum']}")
    if "minimum" in schema and _TYPES["number"](value) and value < schema["minimum"]:
        out.append(f"{where}: {value} is below the minimum {schema['minimum']}")
    if isinstance(value, list):
        n = len(value)
        if n < schema.get("minItems", 0):
            out.append(f"{where}: {n} items, at least {schema['minItems']} required")
        if n > schema.get("maxItems", n):
            out.append(f"{where}: {n} items, at most {schema['maxItems']} allowed")
        if "items" in schema:
            for i, v in enumerate(value):
                out += errors(schema["items"], v, f"{path}[{i}]")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        out += [f"{where}: required field {k!r} is missing"
                for k in schema.get("required", []) if k not in value]
        extra = schema.get("additionalProperties", True)
        for k, v in value.items():
            sub = f"{path}.{k}" if path else k
            if k in props:
                out += errors(props[k], v, sub)
            elif extra is False:
                out.append(f"{sub}: unknown field (the schema allows no other fields)")
            elif isinstance(extra, dict):
                out += errors(extra, v, sub)
    return out


def check_log(log: Any, limit: int = 20) -> dict[str, list[str]]:
    """Validate every JSON message of a :class:`~gcs.flightlog.reader.LogData` against the
    schema its channel carries in the file; topic -> the first ``limit`` errors (topics
    without errors are left out)."""
    out: dict[str, list[str]] = {}
    for name, td in sorted(log.topics.items()):
        if td.encoding != "json":
            continue
        if not td.schema_data:
            out[name] = ["the channel has no JSON schema"]
            continue
        schema = json.loads(td.schema_data)
        found: list[str] = []
        for i, m in enumerate(td.messages):
            found += [f"message {i} (t = {td.t[i]:.3f} s): {e}" for e in errors(schema, m)]
            if len(found) >= limit:
                break
        if found:
            out[name] = found[:limit]
    return out

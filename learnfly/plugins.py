"""Plug-in names: position controllers and learners registered through Python entry points.

Two entry-point groups (``importlib.metadata``), one name per entry:

* ``learnfly.controllers``: ``name = "package.module:factory"``, ``factory(model)``
  returns an :class:`fcc.controllers.PositionController` (``model`` a
  :class:`fcc.controllers.VehicleModel`);
* ``learnfly.learners``: ``name = "package.module:factory"``, ``factory(model, params)``
  returns a :class:`gcs.learning.factory.Learner` (``model`` a lifted model, ``params``
  the mission's Table 9.1-style parameters).

learnfly registers its own (``px4``, ``l1``, ``mrac``, ``mrac-hedging``; ``s-ilc``,
``k-ilc``) in its ``pyproject.toml``; they are also known without the installed metadata
(:data:`BUILTIN_CONTROLLERS`, :data:`BUILTIN_LEARNERS`), and a plug-in cannot take their
names. Here only names and entry points are handled (learnfly imports neither fcc nor gcs);
:mod:`fcc.controllers` and :mod:`gcs.learning.factory` load them. The lookup is made when
asked (a package installed while a process runs is seen by its next lookup), except
where a module keeps the names it found at import (``fcc.controllers.NAMES``).
docs/extending.md has a worked example.
"""

from __future__ import annotations

import importlib.metadata as md
import re
from typing import Any

CONTROLLER_GROUP = "learnfly.controllers"
LEARNER_GROUP = "learnfly.learners"
BUILTIN_CONTROLLERS = ("px4", "mrac", "mrac-hedging", "l1")
BUILTIN_LEARNERS = ("s-ilc", "k-ilc")
_NAME = re.compile(r"[a-z0-9][a-z0-9_.-]{0,31}")  # a mission file / wire name


class PluginError(ValueError):
    """A plug-in that cannot be named or loaded (the message names it and its package)."""


def entry_points(group: str) -> dict[str, md.EntryPoint]:
    """The entry points of ``group`` by name (the first of a name wins; invalid names,
    i.e. not ``[a-z0-9][a-z0-9_.-]{0,31}``, are left out)."""
    out: dict[str, md.EntryPoint] = {}
    for ep in md.entry_points(group=group):
        if _NAME.fullmatch(ep.name) and ep.name not in out:
            out[ep.name] = ep
    return out


def _names(group: str, builtin: tuple[str, ...]) -> tuple[str, ...]:
    return builtin + tuple(sorted(n for n in entry_points(group) if n not in builtin))


def controller_names() -> tuple[str, ...]:
    """Every position controller a mission may name: the built-ins, then the plug-ins."""
    return _names(CONTROLLER_GROUP, BUILTIN_CONTROLLERS)


def learner_names() -> tuple[str, ...]:
    """Every learner a mission may name (``learning.algorithm``), built-ins first."""
    return _names(LEARNER_GROUP, BUILTIN_LEARNERS)


def load(group: str, name: str) -> Any:
    """The object the entry point ``name`` of ``group`` names (``PluginError`` if there is
    none or it does not import)."""
    ep = entry_points(group).get(name)
    if ep is None:
        raise PluginError(f"no {group} entry point {name!r}")
    try:
        return ep.load()
    except Exception as exc:  # noqa: BLE001 - any import failure of foreign code
        dist = getattr(ep.dist, "name", "?")
        raise PluginError(f"{group} {name!r} = {ep.value!r} (package {dist}) does not load: "
                          f"{type(exc).__name__}: {exc}") from exc


__all__ = ["BUILTIN_CONTROLLERS", "BUILTIN_LEARNERS", "CONTROLLER_GROUP", "LEARNER_GROUP",
           "PluginError", "controller_names", "entry_points", "learner_names", "load"]

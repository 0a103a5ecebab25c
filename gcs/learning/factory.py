"""The learners a mission can name (``learning.algorithm``), built in one place.

A learner is anything with ``update(U_j, Y_j, Y_d) -> ILCStep`` (:class:`Learner`); the
runner builds it from the mission, ``gcs learn`` from the iteration records of a log, both
through :func:`build_learner` with the Table 9.1-style parameters
(P0, R, Q, W_e, W_du, W_u, accel_max).

Plug-ins: a package adds a learner through the entry-point group ``learnfly.learners``
(``name = "pkg.module:factory"``, :mod:`learnfly.plugins`); ``factory(model, params)``
returns a :class:`Learner` (``model`` the :class:`~.lifted.LiftedModel`, ``params`` the
mapping above). docs/extending.md has a worked example.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from learnfly import plugins

from .kilc import KalmanILC, KILCParams
from .lifted import LiftedModel
from .qilc import AccelBounds, ILCStep, QILCWeights
from .silc import SILCParams, SmootherILC

ALGORITHMS = (*plugins.BUILTIN_LEARNERS, "none")


def algorithms() -> tuple[str, ...]:
    """Every ``learning.algorithm`` a mission may name: built-ins, plug-ins, then 'none'."""
    return (*plugins.learner_names(), "none")


@runtime_checkable
class Learner(Protocol):
    """One trial's offline update: U_{j+1} from U_j, Y_j and Y_d (all (N, axes), m).

    ``update`` returns an :class:`~.qilc.ILCStep` (``U_next`` the next table, (N, axes) m;
    its other fields may stay at their defaults)."""

    def update(self, U_j: np.ndarray, Y_j: np.ndarray, Y_d: np.ndarray) -> ILCStep: ...


LearnerFactory = Callable[[LiftedModel, Mapping[str, Any]], Learner]


def build_learner(algorithm: str, model: LiftedModel,
                  params: Mapping[str, Any]) -> Learner | None:
    """The learner of ``algorithm`` ('s-ilc' | 'k-ilc' | a plug-in) on ``model``; None for
    'none'."""
    if algorithm == "none":
        return None
    if algorithm not in ALGORITHMS:
        if algorithm not in plugins.entry_points(plugins.LEARNER_GROUP):
            raise ValueError(f"unknown learning algorithm {algorithm!r} (known: "
                             f"{', '.join(algorithms())})")
        learner = plugins.load(plugins.LEARNER_GROUP, algorithm)(model, params)
        if not isinstance(learner, Learner):
            raise ValueError(f"learner {algorithm!r}: {type(learner).__name__} has no "
                             "update(U_j, Y_j, Y_d)")
        return learner
    weights = QILCWeights(W_e=params["W_e"], W_du=params["W_du"], W_u=params["W_u"])
    a_max = params.get("accel_max")
    bounds = None if a_max is None else AccelBounds(-a_max, a_max)
    if algorithm == "s-ilc":
        return SmootherILC(model, SILCParams(P0=params["P0"], R=params["R"], Q=params["Q"],
                                             weights=weights), bounds)
    return KalmanILC(model, KILCParams(P0=params["P0"], R=params["R"], Q=params["Q"],
                                       weights=weights), bounds)


def smoother_ilc(model: LiftedModel, params: Mapping[str, Any]) -> Learner:
    """``s-ilc`` as an entry point (``learnfly.learners``)."""
    return build_learner("s-ilc", model, params)


def kalman_ilc(model: LiftedModel, params: Mapping[str, Any]) -> Learner:
    """``k-ilc`` as an entry point (``learnfly.learners``)."""
    return build_learner("k-ilc", model, params)

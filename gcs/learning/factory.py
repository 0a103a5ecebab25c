"""The learners a mission can name (``learning.algorithm``), built in one place.

A learner is anything with ``update(U_j, Y_j, Y_d) -> ILCStep`` (:class:`Learner`); the
runner builds it from the mission, ``gcs learn`` from the iteration records of a log, both
through :func:`build_learner` with the Table 9.1-style parameters
(P0, R, Q, W_e, W_du, W_u, accel_max).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from .kilc import KalmanILC, KILCParams
from .lifted import LiftedModel
from .qilc import AccelBounds, ILCStep, QILCWeights
from .silc import SILCParams, SmootherILC

ALGORITHMS = ("s-ilc", "k-ilc", "none")


class Learner(Protocol):
    """One trial's offline update: U_{j+1} from U_j, Y_j and Y_d (all (N, axes), m)."""

    def update(self, U_j: np.ndarray, Y_j: np.ndarray, Y_d: np.ndarray) -> ILCStep: ...


def build_learner(algorithm: str, model: LiftedModel,
                  params: Mapping[str, Any]) -> Learner | None:
    """The learner of ``algorithm`` ('s-ilc' | 'k-ilc') on ``model``; None for 'none'."""
    if algorithm == "none":
        return None
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown learning algorithm {algorithm!r} (known: "
                         f"{', '.join(ALGORITHMS)})")
    weights = QILCWeights(W_e=params["W_e"], W_du=params["W_du"], W_u=params["W_u"])
    a_max = params.get("accel_max")
    bounds = None if a_max is None else AccelBounds(-a_max, a_max)
    if algorithm == "s-ilc":
        return SmootherILC(model, SILCParams(P0=params["P0"], R=params["R"], Q=params["Q"],
                                             weights=weights), bounds)
    return KalmanILC(model, KILCParams(P0=params["P0"], R=params["R"], Q=params["Q"],
                                       weights=weights), bounds)

"""Offline learning of the GCS (thesis Chapters 8-9): pure functions and frozen values.

* :mod:`.lifted` -- lifted models ``Y = F U + D`` with delay and relative-degree shift.
* :mod:`.smoother` -- RTS smoother of the random-walk disturbance (Algorithm 3).
* :mod:`.qilc` -- Q-ILC input update eq. (9.6) with acceleration bounds eq. (9.7)-(9.9).
* :mod:`.banded`, :mod:`.qp_banded` -- its O(N) solver (rational realisation of F, banded
  KKT); :mod:`.ipm` the interior point both solvers share.
* :mod:`.silc` -- smoother-based ILC (S-ILC).
* :mod:`.kilc` -- Kalman-filter ILC baseline (K-ILC, Schoellig et al.).
* :mod:`.sysid` -- closed-loop identification (subspace, with delay estimation).
* :mod:`.metrics` -- ||E||_2, e_pos (eq. 9.11, from :mod:`learnfly.metrics`), Table 9.4
  indicators.
* :mod:`.factory` -- the learners a mission names (``build_learner``).
"""

from .kilc import KalmanILC, KILCParams, kalman_update
from .lifted import LiftedModel, lift_continuous, lift_discrete
from .metrics import e_pos, error_norm, relative_indicators, steady_state
from .qilc import AccelBounds, ILCStep, QILCUpdater, QILCWeights, second_difference
from .silc import SILCParams, SmootherILC
from .smoother import rts_random_walk, smoother_operator

__all__ = [
    "AccelBounds",
    "ILCStep",
    "KILCParams",
    "KalmanILC",
    "LiftedModel",
    "QILCUpdater",
    "QILCWeights",
    "SILCParams",
    "SmootherILC",
    "e_pos",
    "error_norm",
    "kalman_update",
    "lift_continuous",
    "lift_discrete",
    "relative_indicators",
    "rts_random_walk",
    "second_difference",
    "smoother_operator",
    "steady_state",
]

"""Adaptive-control building blocks shared by the FCC and the thesis studies.

* :mod:`fcc.adaptive.projection` -- the smooth norm-ball projection of eq. (3.37) and the
  element-wise (rectangular) projection used by the Ch. 2 MRAC (eq. 2.21).
* :mod:`fcc.adaptive.robust` -- sigma-modification (eq. 3.46), the tanh robust term and its
  bound (eq. 3.27), element-wise absolute value and "plus" operators (Lemma 1, Lemma 2,
  eq. 4.33).
* :mod:`fcc.adaptive.mrac` -- Ch. 2 xy MRAC, standard (eq. 2.18) and hedging (eq. 2.19).
* :mod:`fcc.adaptive.cascade` -- Ch. 2 position cascade: altitude eq. (2.4), attitude
  extraction eqs. (2.5)-(2.6), limits and fallback -> attitude + thrust set-point.
* :mod:`fcc.adaptive.lmi` -- minimum attitude bandwidth of Remark 4 (``python -m
  fcc.adaptive.lmi``).
* :mod:`fcc.adaptive.l1` -- L1 augmentation of the PX4 position loop (§10.4.1).
* :mod:`fcc.adaptive.linear_model` -- the linear design model eqs. (2.14)-(2.17).

All functions are pure: they take arrays and return new arrays, never mutate their inputs.
"""

from fcc.adaptive.projection import (
    ProjectionCase,
    projection_case,
    rectangular_projection,
    smooth_projection,
)
from fcc.adaptive.robust import (
    ALPHA_STAR,
    X_STAR,
    abs_elementwise,
    plus,
    sigma_modification,
    tanh_bound_lhs,
    tanh_robust_term,
)

__all__ = [
    "ALPHA_STAR",
    "X_STAR",
    "ProjectionCase",
    "abs_elementwise",
    "plus",
    "projection_case",
    "rectangular_projection",
    "sigma_modification",
    "smooth_projection",
    "tanh_bound_lhs",
    "tanh_robust_term",
]

"""Adaptive-control building blocks shared by the FCC and the thesis studies.

* :mod:`fcc.adaptive.projection` -- the smooth norm-ball projection of eq. (3.37) and the
  element-wise (rectangular) projection used by the Ch. 2 MRAC (eq. 2.21).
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

__all__ = [
    "ProjectionCase",
    "projection_case",
    "rectangular_projection",
    "smooth_projection",
]

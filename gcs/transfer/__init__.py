"""H-infinity transfer learning between a source and a target system (thesis Chapter 10).

* :mod:`.weights` -- ``makeweight``-like first-order performance weight W(s).
* :mod:`.plants` -- source/target models with dead time; uncertain families (samples, corners).
* :mod:`.structure` -- fixed map structure eq. (10.10), Hurwitz by construction.
* :mod:`.maps` -- the frozen :class:`TransferMap` and the verified weighted norm.
* :mod:`.synthesis` -- robust min-max of eq. (10.7) on a frequency grid, verified with
  ``control.norm``.
* :mod:`.apply` -- u_2 = M u_1^L on a set-point table (Algorithm 4's transfer step; the
  mission itself is flown by :mod:`gcs.transfer_runner`), and :func:`learn`, the plant-level
  trial loop of the Table 10.2 study.
"""

from .apply import discretise_map, learn, transfer_setpoints
from .plants import Plant, coefficient_family, responses, second_order, second_order_family
from .structure import MapStructure, factor_params, poly_from_factors
from .synthesis import SynthesisOptions, TransferMap, map_tf, synthesize_map, weighted_norm
from .weights import makeweight

__all__ = [
    "MapStructure",
    "Plant",
    "SynthesisOptions",
    "TransferMap",
    "coefficient_family",
    "discretise_map",
    "factor_params",
    "learn",
    "makeweight",
    "map_tf",
    "poly_from_factors",
    "responses",
    "second_order",
    "second_order_family",
    "synthesize_map",
    "transfer_setpoints",
    "weighted_norm",
]

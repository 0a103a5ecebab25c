"""Lane accessors: one source over a single vehicle's state vector or a block of members.

Written over (array, row, lane), a function serves the single vehicle (``lanes=None``:
plain vectors, the lane ignored) and a block of :data:`LANES` members stored
member-innermost (``lanes`` = the members in the block: row ``i`` of lane ``j`` at
``i * LANES + j``). With the row stride a compile-time constant and the lane count a
run-time value, LLVM vectorises the loops over lanes across vehicles
(:mod:`fcu_sim.physics.quadrotor`, docs/performance.md).
"""

from __future__ import annotations

from numba import types
from numba.extending import overload

LANES = 32  # members per block (docs/performance.md: 16 and 64 ran slower)


def n_lanes(lanes):
    """Lanes in a block: 1 for ``lanes=None``, else ``lanes`` (<= :data:`LANES`)."""


def get(a, i, j, lanes):
    """Row ``i`` of lane ``j``."""


def put(a, i, j, lanes, v):
    """Set row ``i`` of lane ``j`` to ``v``."""


@overload(n_lanes)
def _nl_impl(lanes):
    if lanes is None or isinstance(lanes, types.NoneType):
        return lambda lanes: 1
    return lambda lanes: lanes  # a run-time count: LLVM vectorises, does not unroll


@overload(get)
def _get_impl(a, i, j, lanes):
    if lanes is None or isinstance(lanes, types.NoneType):
        return lambda a, i, j, lanes: a[i]
    return lambda a, i, j, lanes: a[i * LANES + j]


@overload(put)
def _put_impl(a, i, j, lanes, v):
    if lanes is None or isinstance(lanes, types.NoneType):
        def put1(a, i, j, lanes, v):
            a[i] = v
        return put1

    def put_lane(a, i, j, lanes, v):
        a[i * LANES + j] = v
    return put_lane

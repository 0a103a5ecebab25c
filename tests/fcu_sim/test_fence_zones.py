"""The uploaded-fence geometry (fcu_sim.fence_zones): PX4's inclusion / exclusion rule,
excursion distances, and a clipped hold that is always inside."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fcu_sim.fence_zones import Zone, ZoneFence
from fcu_sim.geofence import Geofence

PENTAGON = Zone(True, ((4.0, -2.0), (4.0, 2.0), (0.0, 2.5), (-3.0, 0.0), (0.0, -2.5)))
HOLE = Zone(False, center=(-1.5, 1.5), radius=0.5)
FENCE = ZoneFence((PENTAGON, HOLE), Geofence.arena())


@pytest.mark.parametrize("p, inside, excursion", [
    ((0, 0, -2), True, 0.0), ((3.9, 0, -2), True, 0.0), ((4.1, 0, -2), False, 0.1),
    ((5.5, 0, -2), False, 1.5), ((-1.5, 1.5, -2), False, 0.5), ((-1.5, 1.1, -2), False, 0.1)])
def test_inclusion_and_exclusion_as_px4(p, inside, excursion):
    assert FENCE.contains(p) is inside
    assert FENCE.excursion(p) == pytest.approx(excursion, abs=1e-9)


def test_two_inclusions_are_a_union_and_the_arena_box_still_bounds():
    f = ZoneFence((Zone(True, center=(0, 0), radius=1), Zone(True, center=(2.5, 0), radius=1)))
    assert f.contains((0, 0, 0)) and f.contains((2.5, 0.5, 0)) and not f.contains((1.25, 0.9, 0))
    big = ZoneFence((Zone(True, center=(0, 0), radius=50),), Geofence.arena())
    assert not big.contains((7, 0, -1))  # an upload narrows the arena, never widens it


def test_invalid_zones_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="needs >= 3"):
        Zone(True, ((0, 0), (1, 0)))
    with pytest.raises(ValueError, match="radius = 0"):
        Zone(False, center=(0, 0), radius=0.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-8, 8), st.floats(-5, 5), st.booleans())
def test_a_clipped_hold_is_inside_and_no_farther_than_needed(n, e, hole):
    fence = FENCE if hole else ZoneFence((PENTAGON,), Geofence.arena())
    p = np.array([n, e, -2.0])
    q = fence.clip(p)
    assert fence.contains(q)
    if fence._deep_inside(p, 0.05):
        assert np.allclose(q, p)
    elif not hole:  # moved at most the excursion plus 10 cm (the inset, sharp vertices)
        assert np.linalg.norm(q - p) <= fence.excursion(p) + 0.1

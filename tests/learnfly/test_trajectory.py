"""The eight-shape of eq. (9.13): smooth start/stop, same start and end hover, thesis speeds."""

import numpy as np
import pytest

from learnfly.trajectory import EightShape


def test_eight_shape_starts_and_ends_in_hover_at_the_same_point():
    ref = EightShape(laps=2)
    t, p = ref.sampled(0.001)
    assert p[0] == pytest.approx([0.0, 1.0, -2.0])
    assert p[-1] == pytest.approx(p[0], abs=1e-9)
    v = np.gradient(p, t, axis=0)
    a = np.gradient(v, t, axis=0)
    assert np.linalg.norm(v[0]) < 1e-6 and np.linalg.norm(v[-1]) < 1e-3
    # eq. (9.13) at full speed: the thesis quotes v_max = 2.1 m/s, a_max = 4 m/s² (§9.4.4);
    # the formula itself peaks at (π/2)·√2 = 2.22 m/s (at s = 1)
    assert np.max(np.linalg.norm(v, axis=1)) == pytest.approx(np.pi / 2 * np.sqrt(2), abs=1e-3)
    assert np.max(np.linalg.norm(a, axis=1)) < 5.5  # π²/2 = 4.93 plus the ramps
    # continuous acceleration: no jumps between samples
    assert np.max(np.abs(np.diff(a, axis=0))) < 0.05


def test_full_speed_part_is_eq_9_13():
    ref = EightShape(laps=2, ramp=2.0)
    t = np.array([3.0, 3.3, 4.1])  # inside the constant-rate part (s = t - 1)
    s = t - 1.0
    p = ref.position(t)
    assert p[:, 0] == pytest.approx(0.5 * np.sin(np.pi * s))
    assert p[:, 1] == pytest.approx(np.cos(np.pi / 2 * s))


def test_time_scale_slows_down_and_bad_values_are_refused():
    assert EightShape(time_scale=2.0).duration == pytest.approx(2 * EightShape().duration)
    with pytest.raises(ValueError, match="laps = 0"):
        EightShape(laps=0)
    with pytest.raises(ValueError, match="time_scale"):
        EightShape(time_scale=0.0)

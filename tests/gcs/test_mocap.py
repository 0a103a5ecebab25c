"""Mocap emulator: rate, latency, noise level, interpolation, dropouts, occlusions."""

import numpy as np
import pytest

from gcs.arena import load_arena
from gcs.mocap import MocapEmulator, TruthSample
from learnfly.config import ConfigError


def _feed(emu, t_end, fn, rate=250.0):
    frames = []
    for k in range(int(t_end * rate) + 1):
        t = k / rate
        emu.on_truth("antx", TruthSample(t, fn(t), np.array([1.0, 0, 0, 0])))
        frames.extend(emu.poll(t))
    return frames


def test_rate_latency_interpolation_and_noise():
    arena = load_arena("flyart")
    emu = MocapEmulator(arena.mocap, ["antx"], seed=1)
    frames = _feed(emu, 10.0, lambda t: np.array([t, 0.0, -2.0]))
    t_cap = np.array([f.capture_time for f in frames])
    assert np.allclose(np.diff(t_cap), 1.0 / arena.mocap.rate_hz)  # 100 Hz camera clock
    assert len(frames) == pytest.approx(10.0 * arena.mocap.rate_hz, abs=2)
    # positions are the truth at the capture instant (interpolated) plus sub-mm noise
    err = np.array([f.position[0] - f.capture_time for f in frames])
    assert abs(err.mean()) < 1e-4
    assert err.std() == pytest.approx(arena.mocap.position_std, rel=0.1)  # N = 1000


def test_published_after_the_latency():
    arena = load_arena("flyart")
    emu = MocapEmulator(arena.mocap, ["antx"], seed=1)
    emu.on_truth("antx", TruthSample(0.0, np.zeros(3), np.array([1.0, 0, 0, 0])))
    assert emu.poll(0.004) == []  # captured at 0, due at 0.005
    (frame,) = emu.poll(0.005)
    assert frame.capture_time == 0.0 and frame.tracking_valid


def test_scheduled_occlusion_and_random_dropouts(tmp_path):
    text = (load_arena("flyart").source and open(load_arena("flyart").source).read())
    text = text.replace("occlusions: []", "occlusions: [{body: antx, start: 2.0, duration: 0.5}]")
    text = text.replace("dropout_probability: 0.0", "dropout_probability: 0.1")
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    arena = load_arena(str(path))
    emu = MocapEmulator(arena.mocap, ["antx"], seed=2)
    frames = _feed(emu, 5.0, lambda t: np.zeros(3))
    t_cap = np.array([f.capture_time for f in frames])
    assert not np.any((t_cap >= 2.0) & (t_cap < 2.5))
    # outside the occlusion about 10 % of the frames are lost (N = 450, 3 sigma ≈ 4 %)
    expected = (5.0 - 0.5) * 100 + 1
    assert len(frames) == pytest.approx(0.9 * expected, abs=0.05 * expected)
    assert emu.frames_dropped >= 50


def test_bad_arena_file_names_the_field(tmp_path):
    text = open(load_arena("flyart").source).read().replace("rate_hz: 100.0", "rate_hz: 500.0")
    path = tmp_path / "a.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"mocap.rate_hz = 500, must be in \[30, 240\]"):
        load_arena(str(path))

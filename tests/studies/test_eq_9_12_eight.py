"""The numbers docs/vehicles.md and the README quote come from these scripts."""

import json

import numpy as np
import pytest

from learnfly.trajectory import EightShape
from learnfly.vehicle import load_description
from studies import eight_limits, eq_9_12_eight


def test_first_trial_on_eq_9_12_is_0_83_m():
    out = eq_9_12_eight.first_trial(dt=1e-3)
    assert out["e_pos"] == pytest.approx(0.8274, abs=5e-4)
    assert out["window_s"] == pytest.approx([0.3, 6.3])
    # the learner's lifted model is an independent computation of the same trial
    assert eq_9_12_eight.lifted_first_trial() == pytest.approx(out["e_pos"], abs=1e-6)


def test_first_trial_converges_with_the_grid():
    coarse = eq_9_12_eight.first_trial(dt=5e-3)["e_pos"]
    fine = eq_9_12_eight.first_trial(dt=2.5e-4)["e_pos"]
    assert coarse == pytest.approx(fine, abs=1e-6)  # exact ZOH + exact shift: grid-free


def test_a_slower_eight_is_tracked_better():
    slow = eq_9_12_eight.first_trial(dt=5e-3, shape=EightShape(time_scale=3.0))["e_pos"]
    assert slow < 0.5 * eq_9_12_eight.first_trial(dt=5e-3)["e_pos"]


def test_the_study_uses_the_vehicle_files_loop():
    tg = load_description("antx").targets
    assert tg.position_num == eq_9_12_eight.NUM
    assert np.allclose(tg.position_den, eq_9_12_eight.DEN)
    assert tg.position_delay == eq_9_12_eight.DELAY


def test_dt_must_divide_the_sampling_and_the_delay():
    with pytest.raises(ValueError, match="dt = 0.003"):
        eq_9_12_eight.first_trial(dt=0.003)
    with pytest.raises(ValueError, match="dt = 0.2"):
        eq_9_12_eight.first_trial(dt=0.2)


def test_script_prints_json(capsys):
    assert eq_9_12_eight.main(["--dt", "5e-3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert round(out["e_pos"], 2) == 0.83 and out["delay"] == "exact shift"


def test_eight_limits_are_2_22_and_5_24():
    out = eight_limits.limits(step=1e-4)
    assert round(out["v_max"], 2) == 2.22 and round(out["a_max"], 2) == 5.24


def test_the_docs_quote_what_the_scripts_print():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    vehicles = (root / "docs" / "vehicles.md").read_text()
    e = eq_9_12_eight.first_trial(dt=5e-3)["e_pos"]
    assert f'"e_pos": {e:.4f}' in vehicles and f"{e:.2f} m" in vehicles
    lim = eight_limits.limits(step=1e-4)
    for doc in ("vehicles.md", "reproduction.md"):
        text = (root / "docs" / doc).read_text()
        assert f"{lim['v_max']:.2f} m/s" in text and f"{lim['a_max']:.2f} m/s²" in text

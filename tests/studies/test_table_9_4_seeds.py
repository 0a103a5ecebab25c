"""studies.table_9_4_seeds: the estimator evidence and the paired summary (no flights)."""

import numpy as np
import pytest

from studies.table_9_4_seeds import estimator_gains, summarise


def test_kilc_gain_after_one_trial_with_table_9_1():
    g = estimator_gains(P0=0.1, R=0.01, Q=0.1, N=121, trials=3)
    assert g["kilc_gain"][0] == pytest.approx(0.1 / 0.11)  # 0.909
    assert g["kilc_gain"][1] == pytest.approx(0.916, abs=1e-3)
    assert g["silc_dc_gain"] == pytest.approx(1.0, abs=0.002)  # the smoother keeps it all
    assert 0.6 < g["silc_noise_gain"] < g["kilc_noise_gain"][0]


def test_a_small_prior_makes_kilc_slow():
    # P(0) = R would halve the first K-ILC gain: the reading the thesis' 44 % gap needs
    assert estimator_gains(P0=0.01, R=0.01, Q=0.1)["kilc_gain"][0] == pytest.approx(0.5)


def test_paired_summary():
    S = np.array([[0.8, 0.10, 0.04], [0.8, 0.12, 0.05]])
    K = np.array([[0.8, 0.11, 0.05], [0.8, 0.12, 0.06]])
    out = summarise({"s-ilc": S, "k-ilc": K})
    p = out["paired_k_minus_s"]
    assert p["mean"] == pytest.approx([0.0, 0.005, 0.01])
    assert p["s_better_share"] == pytest.approx([0.0, 0.5, 1.0])
    assert out["seeds"] == 2 and out["noise_floor_j0_std"] == pytest.approx(0.0)

"""studies.table_2_seeds: the spread and the table (no flights)."""

import pytest

from studies.table_2_seeds import format_table, spread


def test_spread_is_sample_std_and_range():
    s = spread([0.085, 0.111, 0.138])
    assert s["mean"] == pytest.approx(0.11133, abs=1e-5)
    assert s["std"] == pytest.approx(0.026502, abs=1e-5)  # ddof = 1
    assert (s["min"], s["max"]) == (0.085, 0.138)


def test_table_shows_seed_1_and_the_thesis():
    rows = {"standard g100 a=0.05": {
        "seeds": [0, 1], "peak_per_seed": [0.12, 0.1114], "rms_per_seed": [0.03, 0.0294],
        "thesis": (0.1110, 0.0314), "peak": spread([0.12, 0.1114]),
        "rms": spread([0.03, 0.0294])}}
    text = format_table("2.1", rows)
    assert "0.1114" in text and "0.1110 / 0.0314" in text and "[0.111, 0.120]" in text

"""studies.transfer_seeds: the Tables 10.3/10.4 summary over seeds (no flights)."""

from studies.transfer_seeds import format_mission


def test_summary_has_means_ratios_and_the_thesis():
    runs = [{"source": [0.81, 0.16, 0.044], "no_tl": 0.81, "nominal": 0.060,
             "nominal_ratio": 0.074},
            {"source": [0.81, 0.14, 0.046], "no_tl": 0.81, "nominal": 0.054,
             "nominal_ratio": 0.067}]
    text = format_mission("m", runs)
    assert "j=1 0.1500 +- 0.0141 (thesis 0.0902)" in text
    assert "nominal   0.0570 +- 0.0042 (thesis 0.0814)" in text
    assert "ratio to No TL 7.0500 +- 0.4950 % (thesis 11.2 %)" in text
    assert "uncertain" not in text and "[3, 3]" in text


def test_the_l1_source_learns_and_its_table_transfers():
    """§10.4 as the thesis flies it: the source on L1 (in-process, seed 0)."""
    from studies.transfer_seeds import MISSIONS, fly

    r = fly(MISSIONS[1], 0)  # transfer_antx_l1_to_adam0.yaml
    assert len(r["source"]) == 3 and r["source"][-1] < 0.05, r["source"]  # 0.8084 0.1649 0.0441
    assert r["nominal_ratio"] < 0.2 and r["no_tl"] > 0.7, r  # 7.4 % of No TL

"""Reduced in-process Table 2.1 (SITL antx ch2): hedging better than standard on both metrics,
and the Table 2.2 script on the rig (hedging better on the documented stair)."""

import numpy as np

from learnfly.parallel import run_map
from studies.table_2_1 import Case, ch2_design, run_stair
from studies.table_2_2 import rig_design


def test_reduced_table_2_1_and_2_2():
    # shorter holds (3 s instead of 5 s), documented step 0.05 m, seeded, with noise
    cases = [Case("hedging", "antx", "ch2", ch2_design(True, 300.0), 0.05, hold=3.0, seed=3),
             Case("standard", "antx", "ch2", ch2_design(False, 100.0), 0.05, hold=3.0, seed=3),
             Case("rig hedging", "antx_2dof", None, rig_design(True), 0.05, axes=("x",),
                  hold=3.0, seed=3),
             Case("rig standard", "antx_2dof", None, rig_design(False), 0.05, axes=("x",),
                  hold=3.0, seed=3)]
    h, s, rh, rs = run_map(run_stair, cases, workers=2)
    for r in (h, s, rh, rs):
        assert r.fallback == "" and r.t.size > 1000
        assert np.all(np.abs(r.W[:, :2]) <= np.array(r.case.mrac.bounds) + 1e-12)
    assert h.peak < s.peak and h.rms < s.rms
    assert rh.peak < rs.peak and rh.rms < rs.rms
    # the thesis' order of magnitude (Table 2.1: 0.08 / 0.014 m hedging)
    assert 0.02 < h.peak < 0.2 and h.rms < 0.05

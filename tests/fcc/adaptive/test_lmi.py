"""LMI of Remark 4 against the thesis values (§2.4: 5.5 rad/s, §2.5: 2.9 rad/s)."""

import numpy as np
import pytest

from fcc.adaptive.lmi import (
    THESIS_M_MIN,
    axis_model,
    box_corners,
    corner_matrix,
    lmi_feasible,
    minimum_bandwidth,
)


@pytest.mark.parametrize("case", sorted(THESIS_M_MIN))
def test_minimum_bandwidth_within_10_percent_of_thesis(case):
    wn, zeta, bounds, thesis = THESIS_M_MIN[case]
    r = minimum_bandwidth(wn, zeta, bounds, tol=2e-3)
    # acceptance 2: within 10 %; docs/reproduction.md reads 5.7 and 2.90 for the centred box
    assert abs(r.M_min / thesis - 1) < 0.10
    assert r.n_corners == 4


def test_bracket_is_a_feasibility_boundary():
    wn, zeta, bounds, _ = THESIS_M_MIN["2.5"]
    r = minimum_bandwidth(wn, zeta, bounds, tol=2e-3)
    A_r, B = axis_model(wn, zeta)
    corners = box_corners(np.array(bounds).reshape(-1, 1))
    mats = [corner_matrix(A_r, B, W, np.array([1.05 * r.M_min])) for W in corners]
    assert lmi_feasible(mats)
    mats = [corner_matrix(A_r, B, W, np.array([0.95 * r.M_min])) for W in corners]
    assert not lmi_feasible(mats)


def test_each_corner_matrix_is_hurwitz_at_the_minimum():
    # a common Lyapunov matrix implies every corner matrix is Hurwitz (independent check)
    wn, zeta, bounds, _ = THESIS_M_MIN["2.4"]
    r = minimum_bandwidth(wn, zeta, bounds, tol=2e-3)
    A_r, B = axis_model(wn, zeta)
    for W in box_corners(np.array(bounds).reshape(-1, 1)):
        eig = np.linalg.eigvals(corner_matrix(A_r, B, W, np.array([r.M_min * 1.01])))
        assert eig.real.max() < 0


def test_corners_count():
    assert len(box_corners(np.ones((4, 2)))) == 2**8


def test_cli_prints_both_cases(capsys):
    from fcc.adaptive.lmi import main

    assert main([]) == 0
    out = capsys.readouterr().out
    assert "§2.4" in out and "§2.5" in out and "5.50" in out and "2.90" in out

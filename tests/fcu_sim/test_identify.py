"""The identification command pins the thesis' closed loops (issue 2, acceptance 4)."""

import numpy as np
import pytest

from fcu_sim.identify import identify_attitude, identify_position, main


@pytest.mark.parametrize(
    ("vehicle", "profile", "axis", "target"),
    [
        ("antx", "ch2", "roll", 9.0),
        ("antx", "ch2", "pitch", 5.5),
        ("antx_2dof", None, "pitch", 3.0),
    ],
)
def test_attitude_loops_are_first_order_with_the_thesis_bandwidth(vehicle, profile, axis, target):
    fit = identify_attitude(vehicle, profile, axis, seed=0)
    assert fit.target == target
    assert abs(fit.error) < 0.15  # issue 2: within ±15 % (measured: under 1 %)
    assert fit.vaf > 90.0  # a first-order model explains the response


@pytest.mark.parametrize("vehicle", ["antx", "adam0"])
def test_setpoint_to_position_matches_eq_10_12_and_10_13(vehicle):
    resp = identify_position(vehicle, seed=0)
    assert resp.omegas[0] == 0.2 and resp.omegas[-1] == 3.0
    # issue 2: magnitude within 15 % and phase within 15° at every grid point on 0.2-3 rad/s
    assert np.max(np.abs(resp.magnitude_error)) <= 0.15
    assert np.max(np.abs(resp.phase_error_deg)) <= 15.0


def test_cli_help_and_bad_vehicle(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "--vehicle" in capsys.readouterr().out
    from learnfly.config import ConfigError

    with pytest.raises(ConfigError, match="unknown vehicle 'nope'"):
        main(["--vehicle", "nope"])

"""The FCU telemetry body (``fcu_sim.telemetry_digest``): exactly the documented fields,
null set-points while idle, the attitude set-point null when flying on body rates, NaN as
null on the wire."""

from __future__ import annotations

import math

import numpy as np

from fcu_sim.commander import AttitudeSetpoint
from fcu_sim.harness import Simulation
from fcu_sim.telemetry_digest import FIELDS, digest
from learnfly.messages import decode_json, encode_json

EXPECTED = ["position", "velocity", "quaternion", "q_sp", "thrust_sp", "rates_sp", "mode",
            "armed", "landed", "landed_state"]


def test_disarmed_on_the_ground_has_no_setpoints():
    sim = Simulation.create("antx", seed=1)
    sim.run(0.5)
    body = digest(sim.autopilot)
    assert list(body) == EXPECTED == list(FIELDS)
    assert body["q_sp"] is None and body["thrust_sp"] is None and body["rates_sp"] is None
    assert (body["mode"], body["armed"], body["landed"], body["landed_state"]) == \
        ("AUTO_LOITER", False, True, "ON_GROUND")
    np.testing.assert_allclose(body["position"], sim.body.position, atol=0.02)
    assert len(body["velocity"]) == 3
    np.testing.assert_allclose(np.linalg.norm(body["quaternion"]), 1.0, atol=1e-9)


def test_hovering_reports_estimate_and_attitude_thrust_rate_setpoints(antx_hovering):
    sim = antx_hovering
    body = digest(sim.autopilot)
    assert (body["mode"], body["armed"], body["landed"], body["landed_state"]) == \
        ("AUTO_LOITER", True, False, "IN_AIR")
    np.testing.assert_allclose(body["position"], [0.0, 0.0, -2.0], atol=0.05)
    np.testing.assert_allclose(body["velocity"], 0.0, atol=0.1)
    np.testing.assert_allclose(np.linalg.norm(body["q_sp"]), 1.0, atol=1e-9)
    assert abs(body["thrust_sp"] - sim.vehicle.hover_thrust) < 0.05
    assert len(body["rates_sp"]) == 3 and max(map(abs, body["rates_sp"])) < 0.5
    assert body["thrust_sp"] == sim.autopilot.thrust_sp
    assert all(isinstance(v, float) for v in body["position"] + body["q_sp"])


def test_body_rate_offboard_has_no_attitude_setpoint(antx_hovering):
    sim = antx_hovering
    sim.start_offboard()
    sim.remove_task("offboard")
    hover = sim.vehicle.hover_thrust

    def rates(s, t):
        s.send(AttitudeSetpoint(np.full(4, math.nan), hover, np.array([0.0, 0.0, 0.2])))

    sim.add_task(0.02, rates, "rates")
    sim.run(0.5)
    body = digest(sim.autopilot)
    assert body["mode"] == "OFFBOARD" and body["q_sp"] is None
    np.testing.assert_allclose(body["rates_sp"], [0.0, 0.0, 0.2], atol=1e-9)
    assert body["thrust_sp"] == hover


def test_nan_becomes_null_on_the_wire():
    sim = Simulation.create("antx", seed=1)
    sim.autopilot.estimator.x[0, 0] = math.nan  # a broken estimate must still be sent
    msg = decode_json(encode_json(1.25, digest(sim.autopilot)))
    assert msg["t"] == 1.25 and msg["position"][0] is None and msg["q_sp"] is None
    assert set(msg) == {"v", "t", *EXPECTED}

"""PX4 compatibility, second wave (in-process endpoint core): the heartbeat interval is
fixed, PROTOCOL_VERSION, the global origin (GPS_GLOBAL_ORIGIN, SET_GPS_GLOBAL_ORIGIN) and
the global position it gives, take-off below MIS_TAKEOFF_ALT raised, client-read params."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu_sim.harness import Simulation
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from fcu_sim.mavlink.extra_messages import PROTOCOL_VERSION_ID, register
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from tests.fcu_sim.mavlink.mav import stamped as _msg

NAN = math.nan
GPS = mav.MAV_SYS_STATUS_SENSOR_GPS



def _cmd(ep, command, *p, t=0.0):
    p = list(p) + [0.0] * (7 - len(p))
    return ep.handle(_msg(mav.MAVLink_command_long_message, 1, 1, command, 0, *p), "api", t,
                     0.0)


def _texts(ep, t):
    return [m.text if isinstance(m.text, str) else m.text.decode()
            for _, m in ep.periodic(t, 0.0) if m.get_type() == "STATUSTEXT"]


@pytest.fixture
def ep():
    sim = Simulation.create("antx", seed=1, setpoint_delay=0.0)
    return Endpoint(sim, EndpointConfig(), {"api": "onboard"})


def test_heartbeat_interval_cannot_be_changed_nor_turned_off(ep):
    for interval in (-1, 5e6, 0):  # PX4: set_message_interval(HEARTBEAT) -> PX4_ERROR
        out = _cmd(ep, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, interval)
        assert out[0][1].result == mav.MAV_RESULT_FAILED
    due = [t for t in np.arange(0.0, 3.0, 0.004) if 0 in ep.schedules["api"].due(t)]
    assert len(due) == 3  # still 1 Hz
    out = _cmd(ep, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32, -1)  # others still can
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED


def test_protocol_version_on_request_and_decodable(ep):
    register()
    for out in (_cmd(ep, mav.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1),
                _cmd(ep, mav.MAV_CMD_REQUEST_MESSAGE, PROTOCOL_VERSION_ID)):
        assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
        frame = out[1][1].pack(mav.MAVLink(None, 1, 1))
        back = mav.MAVLink(None, 0, 0).decode(bytearray(frame))
        assert (back.get_type(), back.version, back.min_version, back.max_version) == \
            ("PROTOCOL_VERSION", 200, 100, 200)


def test_global_position_needs_a_valid_local_estimate_and_the_gps_bit_follows_it(ep):
    tel = ep.telemetry
    assert not ep.sim.estimate.position_valid
    assert tel.build(33, 0.0) is None  # no GLOBAL_POSITION_INT before EKF2 has one
    st = tel.build(1, 0.0)
    assert st.onboard_control_sensors_present & GPS and not st.onboard_control_sensors_health & GPS
    assert tel.build(24, 0.0).fix_type == 1  # GPS present, no fix
    ep.sim.run(1.0)
    assert ep.sim.estimate.position_valid
    st = tel.build(1, 1.0)
    assert st.onboard_control_sensors_present & st.onboard_control_sensors_health & GPS
    assert tel.build(24, 1.0).fix_type == 3 and tel.build(33, 1.0) is not None
    ep.sim.params.set("SYS_HAS_GPS", 0)  # PX4 with external vision only
    st = tel.build(1, 1.0)
    assert not st.onboard_control_sensors_present & GPS
    assert st.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
    assert tel.build(24, 1.0).fix_type == 0


def test_gps_global_origin_is_the_arena_origin_and_set_gps_global_origin_moves_it(ep):
    assert ep.schedules["api"].interval_us(49) == 1_000_000  # PX4 onboard: 1 Hz
    out = _cmd(ep, mav.MAV_CMD_REQUEST_MESSAGE, 49)
    o = out[1][1]
    assert (o.latitude, o.longitude, o.altitude) == (455_000_000, 92_300_000, 130_000)
    ep.sim.run(1.0)
    lat0 = ep.telemetry.build(33, 1.0).lat
    new = _msg(mav.MAVLink_set_gps_global_origin_message, 1, 473_977_420, 85_455_940,
               488_000, 0)
    out = ep.handle(new, "api", 1.0, 0.0)
    assert out[0][0] is None and out[0][1].latitude == 473_977_420  # on every link
    assert ep.origin == GeodeticOrigin(47.397742, 8.545594, 488.0)
    gp = ep.telemetry.build(33, 1.0)
    n = ep.sim.estimate.position[0]
    assert gp.lat != lat0 and abs(gp.lat - 473_977_420 - n / 0.0111) < 30  # ~1.1 cm / 1e-7 deg
    assert ep.telemetry.build(242, 1.0).altitude == pytest.approx(488_000, abs=60)
    # in the air the origin stays
    assert ep.sim.arm() and ep.sim.takeoff()
    ep.sim.run(4.0)
    ep.handle(_msg(mav.MAVLink_set_gps_global_origin_message, 1, 1, 1, 1, 0), "api", 5.0, 0.0)
    assert ep.origin.lat_deg == pytest.approx(47.397742)
    assert any("only change on the ground" in s for s in _texts(ep, 5.0))


def test_takeoff_below_the_minimum_altitude_is_raised_as_px4(ep):
    ep.sim.run(1.0)
    assert ep.sim.arm()
    mis = ep.sim.params["MIS_TAKEOFF_ALT"]
    out = _cmd(ep, mav.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, 2.0, t=1.0)  # 2 m AMSL
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
    assert any(f"Using minimum takeoff altitude: {mis:.2f} m" in s for s in _texts(ep, 1.0))
    ep.sim.run(8.0)
    up = ep.sim.commander.home[2] - ep.sim.body.position[2]
    assert up == pytest.approx(mis, abs=0.1)


def test_takeoff_above_the_minimum_keeps_its_altitude_and_absurd_ones_are_denied(ep):
    ep.sim.run(1.0)
    assert ep.sim.arm()
    out = _cmd(ep, mav.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, 1e6, t=1.0)
    assert out[0][1].result == mav.MAV_RESULT_DENIED
    home_amsl = ep.home_amsl()
    out = _cmd(ep, mav.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, home_amsl + 3.2, t=1.0)
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
    ep.sim.run(10.0)
    assert ep.sim.commander.home[2] - ep.sim.body.position[2] == pytest.approx(3.2, abs=0.1)


CLIENT_READ = ["RTL_RETURN_ALT", "NAV_DLL_ACT", "COM_RC_IN_MODE", "SYS_AUTOSTART",
               "NAV_ACC_RAD", "GF_MAX_HOR_DIST", "BAT1_N_CELLS", "COM_ARM_WO_GPS",
               "CBRK_SUPPLY_CHK", "SYS_HAS_GPS", "GF_MAX_VER_DIST", "GF_ACTION",
               "NAV_RCL_ACT", "COM_DL_LOSS_T", "MAV_SYS_ID", "CAL_GYRO0_ID", "CAL_ACC0_ID",
               "CAL_MAG0_ID"]


def test_parameters_a_client_reads_are_answered(ep):
    from fcu_sim.mavlink import params as pcodec

    for name in CLIENT_READ:
        out = ep.handle(_msg(mav.MAVLink_param_request_read_message, 1, 1, name.encode(), -1),
                        "api", 0.0, 0.0)
        assert out and pcodec.param_id(out[0][1].param_id) == name, name
    assert len(ep.sim.params.names) == 109


def test_do_change_speed_sets_the_cruise_speed_of_a_reposition(ep):
    sim = ep.sim
    sim.run(1.0)
    assert sim.arm() and sim.takeoff()
    sim.run(8.0)
    out = _cmd(ep, mav.MAV_CMD_DO_CHANGE_SPEED, 1, 0.8, -1, t=sim.t)
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
    assert _cmd(ep, mav.MAV_CMD_DO_CHANGE_SPEED, 1, -1, t=sim.t)[0][1].result == \
        mav.MAV_RESULT_DENIED
    lat, lon, _ = ep.origin.to_geodetic((4.0, 0.0, 0.0))
    out = _cmd(ep, mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, lat, lon, NAN, t=sim.t)
    assert out[0][1].result == mav.MAV_RESULT_ACCEPTED
    peak = 0.0
    for _ in range(800):
        sim.run(0.01)
        peak = max(peak, float(np.linalg.norm(sim.autopilot.active_setpoint.velocity[:2])))
    assert peak == pytest.approx(0.8, abs=1e-6)  # MPC_XY_CRUISE (5 m/s) without it
    assert sim.body.position[0] == pytest.approx(4.0, abs=0.15)


def test_autopilot_version_capabilities_are_what_is_implemented(ep):
    caps = _cmd(ep, mav.MAV_CMD_REQUEST_MESSAGE, 148)[1][1].capabilities
    for bit in ("MISSION_INT", "MISSION_FLOAT", "MISSION_FENCE", "MISSION_RALLY", "COMMAND_INT",
                "PARAM_ENCODE_BYTEWISE", "MAVLINK2", "SET_POSITION_TARGET_LOCAL_NED", "FTP",
                "FLIGHT_TERMINATION"):
        assert caps & getattr(mav, f"MAV_PROTOCOL_CAPABILITY_{bit}"), bit
    for bit in ("TERRAIN", "COMPASS_CALIBRATION",
                "COMPONENT_IMPLEMENTS_GIMBAL_MANAGER", "PARAM_ENCODE_C_CAST"):
        assert not caps & getattr(mav, f"MAV_PROTOCOL_CAPABILITY_{bit}"), bit

"""Unit tests of the pure parts of the MAVLink endpoint, the payloads and the transport
config, checked against independent computations (closed forms, hashlib, struct)."""

from __future__ import annotations

import hashlib
import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fcu_sim.geofence import Geofence
from fcu_sim.harness import Simulation
from fcu_sim.mavlink import params as pcodec
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from fcu_sim.mavlink.frames import split_frames
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.mavlink.setpoints import attitude_target, position_target, vision_fix
from fcu_sim.mavlink.signing import ONE_MINUTE, SignatureChecker, load_key
from fcu_sim.mavlink.streams import StreamSchedule
from learnfly import keys
from learnfly.payloads import TRUTH, PayloadError, decode, encode_truth
from learnfly.transport import TransportError, session_config
from tests.fcu_sim.mavlink.mav import stamped as _msg


def _pack(msg, key=None, ts=1000, link_id=0):
    m = mav.MAVLink(None, 245, 190)
    if key:
        m.signing.secret_key, m.signing.sign_outgoing = key, True
        m.signing.timestamp, m.signing.link_id = ts, link_id
    return msg.pack(m)


# ---- frames and signing --------------------------------------------------------------
def test_split_frames_takes_whole_frames_and_skips_the_rest():
    hb = _pack(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    frames, skipped = split_frames(b"\x00\x01" + hb + hb + hb[:7])
    assert frames == [hb, hb] and skipped == 2 + 7


def test_signature_is_sha256_of_key_and_frame_and_replays_are_rejected():
    key = hashlib.sha256(b"k").digest()
    frame = _pack(mav.MAVLink_ping_message(1, 2, 0, 0), key, ts=5000)
    # independent check of the 48-bit signature (devguide "Message signing")
    assert frame[-6:] == hashlib.sha256(key + frame[:-6]).digest()[:6]
    chk = SignatureChecker(key)
    assert chk.check(frame, now=5000) == "ok"
    assert chk.check(frame, now=5000) == "replayed"
    assert chk.check(_pack(mav.MAVLink_ping_message(1, 2, 0, 0)), 0) == "unsigned"
    wrong = _pack(mav.MAVLink_ping_message(1, 2, 0, 0), b"x" * 32, ts=6000)
    assert chk.check(wrong, 6000) == "bad_signature"
    old = _pack(mav.MAVLink_ping_message(1, 2, 0, 0), key, ts=100, link_id=3)  # new stream
    assert chk.check(old, now=100 + ONE_MINUTE + 1) == "stale_stream"
    assert (chk.counters.accepted, chk.counters.rejected) == (1, 4)


def test_signing_key_file_hex_or_passphrase(tmp_path):
    f = tmp_path / "k"
    f.write_text("ab" * 32)
    assert load_key(f) == bytes.fromhex("ab" * 32)
    f.write_text("secret words\n")
    assert load_key(f) == hashlib.sha256(b"secret words").digest()  # as MAVProxy
    f.write_text("")
    with pytest.raises(ValueError, match="empty"):
        load_key(f)


# ---- set-points ------------------------------------------------------------------------
def test_every_type_mask_is_valid_exactly_when_each_axis_has_something():
    """All 4096 type_mask values (PX4 tests its 512 set-point validity combinations)."""
    for mask in range(4096):
        sp, reason = position_target(1, mask, (1, 2, -3), (0.1, 0.2, 0.3), (0.01, 0.02, 0.03),
                                     0.5, 0.1, 0.0)
        axis_set = all(not (mask >> k & 1 and mask >> (k + 3) & 1 and mask >> (k + 6) & 1)
                       for k in range(3))
        expected = axis_set and not mask & 512
        assert (sp is not None) == expected, (mask, reason)
        if sp is not None:
            for k in range(3):
                assert math.isnan(sp.position[k]) == bool(mask >> k & 1)
                assert math.isnan(sp.velocity[k]) == bool(mask >> (k + 3) & 1)
                assert math.isnan(sp.acceleration[k]) == bool(mask >> (k + 6) & 1)
            assert math.isnan(sp.yaw) == bool(mask & 1024)
            assert math.isnan(sp.yawspeed) == bool(mask & 2048)


def test_body_ned_velocity_is_rotated_by_yaw():
    sp, _ = position_target(8, 0b110111000111, (0, 0, 0), (1.0, 0.0, 0.2), (0, 0, 0), 0, 0,
                            math.pi / 2)
    np.testing.assert_allclose(sp.velocity, [0.0, 1.0, 0.2], atol=1e-12)
    assert position_target(8, 3576, (1, 0, 0), (0, 0, 0), (0, 0, 0), 0, 0, 0.0)[0] is None


def test_attitude_target_rules():
    q = (1.0, 0.0, 0.0, 0.0)
    sp, _ = attitude_target(0b111, q, (0, 0, 0), 0.4)
    assert sp.thrust == 0.4 and np.all(np.isnan(sp.body_rates))
    sp, _ = attitude_target(0b10000000, q, (0.1, -0.1, 0.3), 0.5)  # rates only
    np.testing.assert_allclose(sp.body_rates, [0.1, -0.1, 0.3])
    sp, _ = attitude_target(0b011, q, (0, 0, 0.3), 0.4)  # yaw rate as feed-forward
    assert sp.yawspeed_ff == 0.3
    assert attitude_target(0b111, (2, 0, 0, 0), (0, 0, 0), 0.4)[0] is None  # not unit
    assert attitude_target(0b111, q, (0, 0, 0), 1.2)[0] is None
    assert attitude_target(0b111 | 64, q, (0, 0, 0), 0.4)[0] is None
    assert vision_fix(0.0, (math.nan, 0, 0))[0] is None
    assert vision_fix(0.0, (1, 2, 3), euler=(0, 0, 0.5))[0].yaw == 0.5


# ---- params, geodesy, geofence, streams -----------------------------------------------
def test_int_params_are_bytewise():
    value, ptype = pcodec.encode_value("COM_OBL_RC_ACT", 4)
    assert ptype == 6 and struct.pack("<f", value) == struct.pack("<i", 4)
    assert pcodec.decode_value("COM_OBL_RC_ACT", value, 6) == 4
    assert pcodec.decode_value("COM_OBL_RC_ACT", 4.0, 9) == 4  # a casting client
    assert pcodec.encode_value("MPC_XY_P", 0.5) == (0.5, 9)


def test_geodetic_round_trip_and_scale():
    o = GeodeticOrigin(45.5, 9.23, 130.0)
    lat, lon, alt = o.to_geodetic((10.0, -5.0, -2.0))
    assert alt == 132.0
    np.testing.assert_allclose(o.to_ned(lat, lon, alt), (10.0, -5.0, -2.0), atol=1e-9)
    # 1e-5 deg of latitude is about 1.11 m (meridian radius ~6.37e6 m at 45°)
    assert o.to_ned(45.5 + 1e-5, 9.23, 130.0)[0] == pytest.approx(1.1113, abs=1e-3)


def test_geofence_arena():
    g = Geofence.parse("12x6x4")
    assert g.contains((5.9, -2.9, -3.9)) and not g.contains((6.1, 0, -1))
    assert not g.contains((0, 0, -4.1)) and g.contains((0, 0, 0.2))  # the floor is no breach
    with pytest.raises(ValueError, match="LxWxH"):
        Geofence.parse("12 by 6")


def test_message_interval_semantics():
    s = StreamSchedule("onboard")
    assert s.interval_us(32) == round(1e6 / 30)
    s.set_interval(32, 1e5, 0.0)
    due = [t for t in np.arange(0, 1.0, 0.001) if 32 in s.due(t)]
    assert len(due) == 10  # 10 Hz
    s.set_interval(32, -1, 1.0)
    assert s.interval_us(32) == -1 and 32 not in s.due(2.0)
    s.set_interval(32, 0, 2.0)
    assert s.interval_us(32) == round(1e6 / 30)


# ---- the endpoint on the in-process simulation ----------------------------------------

def test_endpoint_answers_ping_timesync_params_missions_and_requests():
    sim = Simulation.create("antx", seed=1, setpoint_delay=0.0)
    ep = Endpoint(sim, EndpointConfig(), {"api": "onboard"})
    out = ep.handle(_msg(mav.MAVLink_ping_message, 7, 3, 0, 0), "api", 1.0, 0.0)
    assert out[0][1].get_type() == "PING" and out[0][1].target_system == 245
    out = ep.handle(_msg(mav.MAVLink_timesync_message, 0, 42), "api", 1.5, 0.0)
    assert (out[0][1].tc1, out[0][1].ts1) == (1_500_000_000, 42)
    out = ep.handle(_msg(mav.MAVLink_param_request_list_message, 1, 1), "api", 0.0, 0.0)
    names = [pcodec.param_id(m.param_id) for _, m in out]
    assert names == sim.params.names and out[0][1].param_count == len(names)
    out = ep.handle(_msg(mav.MAVLink_mission_request_list_message, 1, 1, 0), "api", 0, 0)
    assert out[0][1].get_type() == "MISSION_COUNT" and out[0][1].count == 0
    out = ep.handle(_msg(mav.MAVLink_command_long_message, 1, 1, 512, 0, 148, 0, 0, 0, 0, 0,
                         0), "api", 0.0, 0.0)
    assert [m.get_type() for _, m in out] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    caps = out[1][1].capabilities
    assert caps & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 and caps & \
        mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    out = ep.handle(_msg(mav.MAVLink_param_set_message, 1, 1, b"MPC_XY_P", 9.0, 9), "api", 0,
                    0)
    assert sim.params["MPC_XY_P"] == 0.9 and out[0][1].param_value == pytest.approx(0.9)
    texts = [m.text for _, m in ep.periodic(0.0, 0.0) if m.get_type() == "STATUSTEXT"]
    assert any("must be in" in (t.decode() if isinstance(t, bytes) else t) for t in texts)
    long = ep.statustext(4, "x" * 120)
    assert [m.chunk_seq for m in long] == [0, 1, 2] and len({m.id for m in long}) == 1


# ---- payloads and transport ------------------------------------------------------------
def test_truth_payload_round_trip_and_errors():
    raw = encode_truth(1.25, (1, 2, -3), (1, 0, 0, 0), (0.1, 0, 0), (0, 0, 0.5), False, True)
    assert len(raw) == 2 + 8 + 4 * 13 + 1 and raw[:2] == b"\x01\x01"
    schema, f = decode(raw)
    assert schema is TRUTH and f["t"] == 1.25 and f["position"] == (1.0, 2.0, -3.0)
    assert f["flags"] == 2
    with pytest.raises(PayloadError, match="unknown payload schema id 1 version 9"):
        decode(b"\x01\x09" + raw[2:])
    with pytest.raises(PayloadError, match="expected"):
        decode(raw[:-1])
    assert keys.truth_key("antx") == "learnfly/world/antx/truth"


def test_zenoh_config_is_loopback_peer_without_scouting():
    for cfg in (session_config(listen=["tcp/127.0.0.1:7447"]),
                session_config(connect=["tcp/127.0.0.1:7447"])):
        assert cfg["mode"] in ("peer", "client")  # never Zenoh's default config
        assert not cfg["scouting"]["multicast"]["enabled"]
        assert not cfg["scouting"]["gossip"]["enabled"]
    assert session_config(listen=["tcp/127.0.0.1:7447"])["mode"] == "peer"
    assert session_config(connect=["tcp/127.0.0.1:7447"])["listen"]["endpoints"] == []
    with pytest.raises(TransportError, match="wildcard"):
        session_config(listen=["tcp/0.0.0.0:7447"])
    with pytest.raises(TransportError, match="not on loopback"):
        session_config(connect=["tcp/10.0.0.2:7447"])
    with pytest.raises(TransportError, match="at least one"):
        session_config()


def test_arming_outside_the_geofence_is_refused():
    sim = Simulation.create("antx", seed=2, setpoint_delay=0.0)
    sim.commander.geofence = Geofence((1.0, 1.0, -4.0), (3.0, 3.0, math.inf))  # not at 0,0
    assert not sim.arm()
    assert sim.commander.prearm_failure(sim.t) == "vehicle outside the geofence"
    sim.commander.geofence = Geofence.arena()
    sim.run(0.05)
    assert sim.arm()


def test_global_int_set_point_becomes_local_ned():
    sim = Simulation.create("antx", seed=2, setpoint_delay=0.0)
    ep = Endpoint(sim, EndpointConfig(), {"api": "onboard"})
    o = ep.cfg.origin
    lat, lon, alt = o.to_geodetic((2.0, -1.0, -1.5))
    m = _msg(mav.MAVLink_set_position_target_global_int_message, 0, 1, 1,
             mav.MAV_FRAME_GLOBAL_INT, 3576, round(lat * 1e7), round(lon * 1e7), alt, 0, 0, 0,
             0, 0, 0, 0, 0)
    ep.handle(m, "api", 1.0, 0.0)
    # 1e-7 deg of latitude is 1.1 cm: the int encoding's resolution
    np.testing.assert_allclose(sim.commander.offboard_sp.position, (2.0, -1.0, -1.5),
                               atol=0.012)
    m.coordinate_frame = 11  # terrain frame: refused
    ep.handle(m, "api", 1.1, 0.0)
    assert ep.counters["Set-point_refused"] == 1

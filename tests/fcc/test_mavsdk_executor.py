"""The MAVSDK executor puts on the wire exactly what :mod:`fcc.mavlink_encoding` says.

A pymavlink "autopilot" heartbeats to a real MAVSDK (the FCC's ``MavsdkExecutor``), which
then executes set-points and poses, good and bad; every message it sends must carry the
fields the encoding predicts (the in-process arena validates those same fields). Also the
telemetry side: MAVSDK flight-mode names become NavState names, the FCU's ATTITUDE stamps
are its clock.
"""

from __future__ import annotations

import math
import os
import time
from types import SimpleNamespace

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from fcc import actions as act  # noqa: E402
from fcc import mavlink_encoding as enc  # noqa: E402
from fcc.mavsdk_executor import MavsdkExecutor, fcu_time, read_fcu  # noqa: E402

NAN = math.nan
CASES = [
    act.PositionSetpoint((1.0, -0.5, -2.0), yaw=0.3),
    act.PositionSetpoint((0.0, 0.0, -2.0), (0.5, 0.0, 0.1), yaw=-1.0),
    act.PositionSetpoint((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.2, -0.1, 0.0), yaw=0.0),
    act.PositionSetpoint((0.0, 0.0, -2.0), yaw=NAN),  # refused by the FCU: yaw not ignored
    act.PositionSetpoint((1e5, 0.0, -2.0), yaw=0.0),  # refused: out of range
    act.AttitudeSetpoint((0.9950, 0.0998, 0.0, 0.0), 0.45),
    act.AttitudeSetpoint((0.9239, 0.0, 0.0, 0.3827), 0.6),
    act.AttitudeSetpoint((2.0, 0.0, 0.0, 0.0), 0.5),  # non-unit: NaN angles, NaN q
    act.AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), 1.5),  # refused: thrust > 1
    act.VisionPose(12.345678, (0.1, -0.2, -1.5), (0.7071068, 0.0, 0.0, 0.7071068)),
]
TYPES = {enc.SetPositionTargetLocalNed: "SET_POSITION_TARGET_LOCAL_NED",
         enc.SetAttitudeTarget: "SET_ATTITUDE_TARGET",
         enc.VisionPositionEstimate: "VISION_POSITION_ESTIMATE"}


def _same(a, b) -> bool:
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return (math.isnan(a) and math.isnan(b)) or a == b


def _matches(expected, msg) -> bool:
    for name in expected.__dataclass_fields__:
        if name == "thrust_body":
            continue  # not in pymavlink's common.xml (MAVSDK sends zeros)
        if not _same(getattr(expected, name), getattr(msg, name)):
            return False
    return True


@pytest.mark.timeout(60)
def test_mavsdk_sends_what_the_encoding_says(autopilot):
    from mavsdk import ComponentType, Configuration, Mavsdk

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    ex = None
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{autopilot.port_for_mavsdk}")
        system = mavsdk.first_autopilot(10.0)
        assert system is not None
        ex = MavsdkExecutor(system)
        for action in CASES:
            expected = enc.encode(action)
            kind = TYPES[type(expected)]
            ex.execute(action)
            seen = []
            end = time.monotonic() + 5.0  # a bound only: the content decides
            while time.monotonic() < end:
                m = autopilot.recv_match(type=kind, blocking=True, timeout=0.2)
                if m is None:
                    continue
                seen.append(m)
                if _matches(expected, m):
                    break
            else:
                raise AssertionError(f"{action}: MAVSDK never sent {expected}; it sent "
                                     f"{seen[-3:]}")
        assert ex.failed == 0
    finally:
        if ex is not None:
            ex.close()
        mavsdk.destroy()


def test_encoding_masks_are_mavsdks():
    m = mavutil.mavlink
    assert enc.TYPE_MASKS[enc.OffboardCall.POSITION_NED] == (
        m.POSITION_TARGET_TYPEMASK_VX_IGNORE | m.POSITION_TARGET_TYPEMASK_VY_IGNORE
        | m.POSITION_TARGET_TYPEMASK_VZ_IGNORE | m.POSITION_TARGET_TYPEMASK_AX_IGNORE
        | m.POSITION_TARGET_TYPEMASK_AY_IGNORE | m.POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE) == 2552
    assert enc.TYPE_MASKS[enc.OffboardCall.POSITION_VELOCITY_ACCELERATION_NED] == \
        m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    f = enc.encode(act.AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), 0.5))
    assert f.type_mask == (m.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                           | m.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                           | m.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
    assert enc.MAV_FRAME_LOCAL_NED == m.MAV_FRAME_LOCAL_NED
    q = (0.9238795, 0.0, 0.3826834, 0.0)  # 45 deg pitch: MAVSDK's q from our angles is q
    assert enc.encode(act.AttitudeSetpoint(q, 0.5)).q == pytest.approx(q, abs=1e-6)
    assert all(math.isnan(x) for x in enc.attitude_euler((1.02, 0.0, 0.0, 0.0)))


def test_telemetry_modes_are_nav_states_and_attitude_stamps_are_the_clock():
    ned = SimpleNamespace(north_m=1.0, east_m=2.0, down_m=-3.0, north_m_s=0.1, east_m_s=0.0,
                          down_m_s=0.0)
    modes = {"HOLD": "AUTO_LOITER", "TAKEOFF": "AUTO_TAKEOFF", "LAND": "AUTO_LAND",
             "OFFBOARD": "OFFBOARD", "READY": "UNKNOWN"}
    for mavsdk_name, nav in modes.items():
        tel = SimpleNamespace(
            position_velocity_ned=lambda: SimpleNamespace(position=ned, velocity=ned),
            flight_mode=lambda n=mavsdk_name: SimpleNamespace(name=n), armed=lambda: True,
            in_air=lambda: True)
        assert read_fcu(tel).mode == nav
    stamps = SimpleNamespace(attitude_euler=lambda: SimpleNamespace(timestamp_us=12_340_000),
                             attitude_quaternion=lambda: SimpleNamespace(timestamp_us=12_320_000))
    assert fcu_time(stamps) == pytest.approx(12.34)
    none = SimpleNamespace(attitude_euler=lambda: SimpleNamespace(timestamp_us=0),
                           attitude_quaternion=lambda: SimpleNamespace(timestamp_us=0))
    assert fcu_time(none) is None

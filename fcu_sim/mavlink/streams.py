"""Telemetry stream scheduling on sim time (pure).

Default rates are PX4 v1.14 SITL's (``docs/fcu_sim.md``): the first number for the onboard
/ API link (``mavlink_main.cpp`` ONBOARD mode), the second for the GCS link (NORMAL mode
with the overrides of SITL's ``px4-rc.mavlink``: 50 Hz LOCAL_POSITION_NED,
GLOBAL_POSITION_INT, ATTITUDE, ATTITUDE_QUATERNION, ATTITUDE_TARGET,
POSITION_TARGET_LOCAL_NED, SERVO_OUTPUT_RAW_0, 20 Hz RC_CHANNELS); 0 is "not streamed on
that link" (still requestable). SET_MESSAGE_INTERVAL changes one stream of one link
(interval −1 disables, 0 restores the default); REQUEST_MESSAGE asks for one copy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# msg id: (name, onboard Hz, gcs Hz)
DEFAULT_RATES: dict[int, tuple[str, float, float]] = {
    0: ("HEARTBEAT", 1.0, 1.0),
    1: ("SYS_STATUS", 5.0, 1.0),
    2: ("SYSTEM_TIME", 1.0, 1.0),
    245: ("EXTENDED_SYS_STATE", 5.0, 1.0),
    32: ("LOCAL_POSITION_NED", 30.0, 50.0),
    33: ("GLOBAL_POSITION_INT", 50.0, 50.0),
    31: ("ATTITUDE_QUATERNION", 50.0, 50.0),
    30: ("ATTITUDE", 100.0, 50.0),
    242: ("HOME_POSITION", 0.5, 0.5),
    24: ("GPS_RAW_INT", 5.0, 1.0),
    147: ("BATTERY_STATUS", 0.5, 0.5),
    74: ("VFR_HUD", 4.0, 4.0),
    83: ("ATTITUDE_TARGET", 10.0, 50.0),
    85: ("POSITION_TARGET_LOCAL_NED", 10.0, 50.0),
    49: ("GPS_GLOBAL_ORIGIN", 1.0, 0.1),
    42: ("MISSION_CURRENT", 1.0, 1.0),  # also sent on every change
    36: ("SERVO_OUTPUT_RAW", 0.0, 50.0),
    65: ("RC_CHANNELS", 0.0, 20.0),
    141: ("ALTITUDE", 10.0, 1.0),
    230: ("ESTIMATOR_STATUS", 1.0, 0.5),
    241: ("VIBRATION", 0.5, 0.1),
    62: ("NAV_CONTROLLER_OUTPUT", 10.0, 1.0),
    105: ("HIGHRES_IMU", 50.0, 0.0),
    331: ("ODOMETRY", 30.0, 0.0),
    111: ("TIMESYNC", 10.0, 0.0),  # autopilot-initiated requests (tc1 = 0)
    436: ("CURRENT_MODE", 0.5, 0.5),  # PX4 v1.15 (standard modes); also requestable
}
# PX4 refuses to change these (MavlinkReceiver::set_message_interval: PX4_ERROR -> FAILED)
UNCONFIGURABLE = {0: "HEARTBEAT"}
MIN_INTERVAL_S = 0.001  # faster requests are clamped to 1 kHz (the physics rate)


@dataclass
class StreamSchedule:
    """Which message ids are due on one link. Times are sim seconds."""

    kind: str  # "onboard" | "gcs"
    intervals: dict[int, float] = field(default_factory=dict)  # msg id -> s (0 = off)
    next_due: dict[int, float] = field(default_factory=dict)

    def __post_init__(self):
        col = 1 if self.kind == "onboard" else 2
        for msg_id, row in DEFAULT_RATES.items():
            self.intervals[msg_id] = 1.0 / row[col] if row[col] > 0 else 0.0
            self.next_due[msg_id] = 0.0

    def set_interval(self, msg_id: int, interval_us: float, t: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics; returns False for an invalid interval."""
        if interval_us == -1:
            self.intervals[msg_id] = 0.0
        elif interval_us == 0:
            row = DEFAULT_RATES.get(msg_id)
            hz = 0.0 if row is None else row[1 if self.kind == "onboard" else 2]
            self.intervals[msg_id] = 1.0 / hz if hz > 0 else 0.0
        elif interval_us > 0:
            self.intervals[msg_id] = max(MIN_INTERVAL_S, interval_us * 1e-6)
        else:
            return False
        self.next_due[msg_id] = t
        return True

    def interval_us(self, msg_id: int) -> int:
        s = self.intervals.get(msg_id, 0.0)
        return -1 if s <= 0 else round(s * 1e6)

    def due(self, t: float) -> list[int]:
        """Message ids due at ``t``; advances their next due time (no catch-up bursts)."""
        out = []
        for msg_id, interval in self.intervals.items():
            if interval <= 0:
                continue
            nd = self.next_due.get(msg_id, t)
            if t + 1e-9 >= nd:
                out.append(msg_id)
                nd += interval
                self.next_due[msg_id] = nd if nd > t else t + interval
        return out

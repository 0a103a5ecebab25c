"""A seeded generator of hostile MAVLink datagrams (pure; no sockets).

Kinds, each drawn with a fixed weight:

* ``noise``      random bytes (sometimes starting with a MAVLink STX);
* ``mutated``    a well-formed frame of a random message type, then broken: a flipped bit,
                 cut short, extended, wrong length byte, wrong CRC, unknown message id;
* ``foreign``    a well-formed frame with random content addressed to another system;
* ``garbage``    well-formed frames of the messages the endpoint acts on, with NaN, inf
                 or out-of-range fields, non-unit quaternions, unknown parameter names
                 and commands, bad indices (each must be refused and change nothing);
* ``flood``      repeated harmless requests (REQUEST_MESSAGE, PARAM_REQUEST_LIST, PING);
* ``oversized``  one datagram of up to 60 kB of concatenated frames and noise;
* ``v1``         MAVLink 1 frames of random content addressed to another system.

Well-formed frames never carry a valid command for this vehicle, so none of them may move
it: that is the point of the test that uses this module.
"""

from __future__ import annotations

import math
import os
import struct

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

NAN, INF = math.nan, math.inf
OTHER_SYSID = 99
# messages whose content acts without a target field: never sent well formed at random
UNTARGETED_ACTIVE = {"HEARTBEAT", "VISION_POSITION_ESTIMATE", "ODOMETRY", "SETUP_SIGNING",
                     "ATT_POS_MOCAP", "VISION_SPEED_ESTIMATE", "VICON_POSITION_ESTIMATE",
                     "GLOBAL_VISION_POSITION_ESTIMATE", "LANDING_TARGET"}


def _flat_index(cls, field: str) -> int | None:
    i = 0
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        if name == field:
            return i
        ftype = cls.fieldtypes[cls.fieldnames.index(name)]
        i += 1 if (n == 0 or ftype == "char") else n
    return None


def frame_v2(msg_id: int, payload: bytes, crc_extra: int, sysid: int = 245,
             compid: int = 190, seq: int = 0) -> bytes:
    hdr = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq, sysid, compid,
                      msg_id & 0xFFFF, msg_id >> 16)
    crc = x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return hdr + payload + struct.pack("<H", crc.crc)


def frame_v1(msg_id: int, payload: bytes, crc_extra: int, sysid: int = 245) -> bytes:
    hdr = struct.pack("<BBBBBB", 0xFE, len(payload), 0, sysid, 190, msg_id & 0xFF)
    crc = x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return hdr + payload + struct.pack("<H", crc.crc)


class Fuzzer:
    KINDS = ("noise", "mutated", "foreign", "garbage", "flood", "oversized", "v1")
    WEIGHTS = (0.15, 0.30, 0.20, 0.25, 0.06, 0.01, 0.03)

    def __init__(self, seed: int, sysid: int):
        self.rng = np.random.default_rng(seed)
        self.sysid = sysid
        self.enc = mav.MAVLink(None, 245, 190)
        self.classes = [c for c in mav.mavlink_map.values() if c.msgname != "BAD_DATA"]
        self.targeted = [c for c in self.classes if "target_system" in c.fieldnames]
        self.counts = dict.fromkeys(self.KINDS, 0)

    # ---- pieces -------------------------------------------------------------------------
    def _random_frame(self, cls, target: int | None = None) -> bytes:
        rng = self.rng
        size = cls.unpacker.size
        payload = rng.bytes(size)
        if target is not None:
            values = list(cls.unpacker.unpack(payload))
            values[_flat_index(cls, "target_system")] = target
            payload = cls.unpacker.pack(*values)
        return frame_v2(cls.id, payload, cls.crc_extra, seq=int(rng.integers(256)))

    def _mutate(self, frame: bytes) -> bytes:
        rng = self.rng
        b = bytearray(frame)
        how = int(rng.integers(6))
        if how == 0:  # flip one bit of the payload or CRC (CRC-16 catches every one)
            i = int(rng.integers(10, len(b)))
            b[i] ^= 1 << int(rng.integers(8))
        elif how == 1:  # cut short
            b = b[:int(rng.integers(1, len(b)))]
        elif how == 2:  # CRC wrong and trailing junk that does not start a frame
            b[-2] ^= 0x5A
            b += bytes(int(x) % 0xFC for x in rng.integers(0, 256, int(rng.integers(1, 40))))
        elif how == 3:  # length byte disagrees with the payload
            b[1] = (b[1] + int(rng.integers(1, 255))) % 256
        elif how == 4:  # CRC wrong
            b[-1] ^= 0xFF
        else:  # a message id nobody knows (keeps a valid CRC for the unknown id)
            payload = bytes(b[10:-2])
            return frame_v2(0xABCDE0 + int(rng.integers(16)), payload, 0)
        return bytes(b)

    def _garbage(self) -> bytes:
        rng, s = self.rng, self.sysid
        bad = [NAN, INF, -INF, 1e9, -1e12, 3.4e38]
        f = float(rng.choice(bad))
        k = int(rng.integers(12))
        e = self.enc
        if k == 0:
            mask = int(rng.choice([0, 3576, 3527, 3135, 3520]))
            vals = [0.0] * 11
            bits = [1 << i for i in range(9)] + [1024, 2048]
            used = [i for i in range(11) if not mask & bits[i]]  # the bad value must count
            vals[int(rng.choice(used))] = f
            m = mav.MAVLink_set_position_target_local_ned_message(0, s, 1, 1, mask, *vals)
        elif k == 1:
            m = mav.MAVLink_set_position_target_local_ned_message(
                0, s, 1, int(rng.choice([0, 2, 7, 9, 21, 255])), 3576, 0, 0, -2, 0, 0, 0, 0, 0, 0,
                0, 0)  # unsupported frames
        elif k == 2:
            m = mav.MAVLink_set_position_target_local_ned_message(0, s, 1, 1, 4095 & ~512,
                                                                  *([0.0] * 11))  # nothing set
        elif k == 3:
            q = [float(x) for x in rng.normal(0, 3, 4)]
            thrust = float(rng.choice([NAN, -1.0, 1.5, INF, 0.4]))
            m = mav.MAVLink_set_attitude_target_message(0, s, 1, int(rng.integers(0, 256)) | 64
                                                        if thrust == 0.4 else 7, q, f, f, f,
                                                        thrust)
        elif k == 4:
            name = bytes(int(x) for x in rng.integers(32, 127, 16))
            m = mav.MAVLink_param_set_message(s, 1, name, float(rng.normal()), 9)
        elif k == 5:
            m = mav.MAVLink_param_set_message(s, 1, b"MPC_XY_P", f, 9)  # NaN / out of range
        elif k == 6:
            m = mav.MAVLink_param_request_read_message(s, 1, b"NOPE", int(rng.integers(
                100, 32767)))
        elif k == 7:  # unknown commands, and harmless ones with NaN / absurd params
            cmd = int(rng.choice([31010, 42000, 65535, 511, 512, 510, 520]))
            m = mav.MAVLink_command_long_message(s, 1, cmd, 0, f, f, f, f, f, f, f)
        elif k == 8:
            m = mav.MAVLink_vision_position_estimate_message(0, f, 0.0, -2.0, 0.0, 0.0, f)
        elif k == 9:
            m = mav.MAVLink_odometry_message(0, 1, 12, 0.0, 0.0, -2.0, [1, 0, 0, 0], 0, 0, 0,
                                             0, 0, 0, [NAN] * 21, [NAN] * 21, 0,
                                             int(rng.choice([0, 1, 4, 6, 8])))  # not vision
        elif k == 10:
            m = mav.MAVLink_mission_count_message(s, 1, int(rng.integers(1, 65535)), 0)
        else:
            m = mav.MAVLink_set_position_target_global_int_message(
                0, s, 1, int(rng.choice([0, 3, 11])), 3576, 0, 0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0)
        return m.pack(e)

    def _flood(self) -> bytes:
        s, k = self.sysid, int(self.rng.integers(3))
        if k == 0:
            m = mav.MAVLink_command_long_message(s, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        elif k == 1:
            m = mav.MAVLink_param_request_list_message(s, 1)
        else:
            m = mav.MAVLink_ping_message(0, 0, 0, 0)
        return m.pack(self.enc) * int(self.rng.integers(1, 20))

    # ---- datagrams ------------------------------------------------------------------------
    def datagram(self) -> tuple[str, bytes, int]:
        """(kind, bytes, number of frames or frame-like pieces in it)."""
        rng = self.rng
        kind = str(rng.choice(self.KINDS, p=self.WEIGHTS))
        self.counts[kind] += 1
        if kind == "noise":
            b = rng.bytes(int(rng.integers(1, 600)))
            if rng.random() < 0.5:
                b = bytes([0xFD]) + b
            return kind, b, 1
        if kind == "mutated":
            cls = self.classes[int(rng.integers(len(self.classes)))]
            return kind, self._mutate(self._random_frame(cls)), 1
        if kind == "foreign":
            cls = self.targeted[int(rng.integers(len(self.targeted)))]
            return kind, self._random_frame(cls, OTHER_SYSID), 1
        if kind == "garbage":
            return kind, self._garbage(), 1
        if kind == "flood":
            b = self._flood()
            return kind, b, max(1, len(b) // 20)
        if kind == "v1":
            cls = self.targeted[int(rng.integers(len(self.targeted)))]
            if cls.id > 255 or cls.unpacker.size > 255:
                return kind, self._garbage(), 1
            values = list(cls.unpacker.unpack(rng.bytes(cls.unpacker.size)))
            values[_flat_index(cls, "target_system")] = OTHER_SYSID
            return kind, frame_v1(cls.id, cls.unpacker.pack(*values), cls.crc_extra), 1
        parts, n = [], 0
        while sum(map(len, parts)) < int(rng.integers(1000, 60000)):
            parts.append(self._mutate(self._random_frame(self.classes[int(rng.integers(
                len(self.classes)))])) if rng.random() < 0.7 else rng.bytes(64))
            n += 1
        return kind, b"".join(parts)[:65000], n

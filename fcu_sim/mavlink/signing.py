"""MAVLink 2 message signing: key files and the incoming-frame check (pure).

A signed frame carries 13 trailing bytes: link id (1), timestamp (6, little endian, units
of 10 µs since 2015-01-01 00:00 UTC), signature (6) = the first 48 bits of
``SHA-256(key ‖ header ‖ payload ‖ CRC ‖ link id ‖ timestamp)`` (devguide "Message
signing"). A frame is accepted when the signature matches and its timestamp is newer than
the last accepted one of its stream ``(link id, sysid, compid)``; a new stream must not be
more than one minute behind the newest timestamp seen. Unlike pymavlink's check, a frame
only advances a stream's timestamp after its signature has been verified, so a forged
frame with a far-future timestamp cannot lock a stream out.
"""

from __future__ import annotations

import hashlib
import hmac
import re
from dataclasses import dataclass, field
from pathlib import Path

from fcu_sim.mavlink.frames import SIGNATURE_LEN, is_signed

EPOCH_2015_UNIX = 1420070400  # 2015-01-01T00:00:00Z
ONE_MINUTE = 60 * 100_000  # in signing timestamp units (10 µs)


class SigningKeyError(ValueError):
    """A signing key file that cannot be used."""


def load_key(path: str | Path) -> bytes:
    """Read a 32-byte signing key from ``path``.

    The file holds either 64 hexadecimal digits (the raw key) or a passphrase, whose
    SHA-256 is the key (as MAVProxy's ``signing key <passphrase>``). Surrounding
    whitespace is ignored.
    """
    path = Path(path)
    try:
        text = path.read_text().strip()
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read the signing key file ({exc.strerror})") \
            from exc
    if not text:
        raise SigningKeyError(f"{path}: the signing key file is empty; write 64 hex digits "
                              "or a passphrase into it")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode()).digest()


def timestamp_from_unix(unix_s: float) -> int:
    """Signing timestamp (10 µs units since 2015) for a Unix time in seconds."""
    return max(0, int((unix_s - EPOCH_2015_UNIX) * 100_000))


def signature(key: bytes, frame_without_sig: bytes) -> bytes:
    """The 6-byte signature of everything up to and including the timestamp."""
    return hashlib.sha256(key + frame_without_sig).digest()[:6]


@dataclass
class SigningCounters:
    accepted: int = 0
    unsigned: int = 0
    bad_signature: int = 0
    replayed: int = 0
    stale_stream: int = 0

    @property
    def rejected(self) -> int:
        return self.unsigned + self.bad_signature + self.replayed + self.stale_stream


@dataclass
class SignatureChecker:
    """Checks incoming frames of one link against ``key``."""

    key: bytes
    counters: SigningCounters = field(default_factory=SigningCounters)
    streams: dict[tuple[int, int, int], int] = field(default_factory=dict)
    newest: int = 0  # newest accepted timestamp (also our own clock's floor)

    def check(self, frame: bytes, now: int) -> str:
        """Return "ok" or the reason for rejecting ``frame`` ("unsigned",
        "bad_signature", "replayed", "stale_stream"); ``now`` is our signing time."""
        if not is_signed(frame) or len(frame) < 12 + SIGNATURE_LEN:
            self.counters.unsigned += 1
            return "unsigned"
        body, sig = frame[:-6], frame[-6:]
        if not hmac.compare_digest(signature(self.key, body), sig):
            self.counters.bad_signature += 1
            return "bad_signature"
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        key = (link_id, frame[5], frame[6])
        last = self.streams.get(key)
        if last is not None and ts <= last:
            self.counters.replayed += 1
            return "replayed"
        if last is None and ts + ONE_MINUTE < max(now, self.newest):
            self.counters.stale_stream += 1
            return "stale_stream"
        self.streams[key] = ts
        self.newest = max(self.newest, ts)
        self.counters.accepted += 1
        return "ok"

"""The sender check of GCS -> FCC commands (issue 15, item 2: "the FCC also checks the
sender of each command"): an HMAC over each command with a key derived from the arena
secret, carried in the Zenoh sample's attachment, so the JSON command itself is unchanged.

Why an HMAC and not Zenoh's source info: source info (publisher id, sequence number) is
declared by the publisher and forwarded as it was put: any session may put a sample with
the GCS's id. Zenoh's user/password authentication ends at the hub; a subscriber does not
learn who the hub authenticated. A MAC is checked end to end, across the hub and any
router, whatever their access control, by the one process that acts on the command.

    key = HMAC-SHA256(secret, "learnfly-arena/command-mac")        (no role's password)
    attachment = 0x01 | nonce (8 bytes) | n (uint64, little endian) | tag (32 bytes)
    tag = HMAC-SHA256(key, "learnfly-command/v1" 0x00 | key expr | 0x00 | nonce | n | payload)

The nonce is random per sending session, ``n`` counts its commands from 1. The FCC accepts a
command only with a valid tag for its own key expression (a command for another vehicle
does not verify) and an ``n`` above the last one accepted from that nonce (a replay is
refused; the time-stamp window of :mod:`learnfly.commands` bounds how old a replay of a
forgotten nonce could be). What it refuses is dropped and counted with reason ``sender``
(:mod:`learnfly.intake`), logged rate-limited. In an open arena (no secret) nothing is
signed nor checked.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import struct
import threading
from collections import OrderedDict

from learnfly.arena_secret import ArenaSecret
from learnfly.intake import DROPS, Drops

VERSION = 1
LENGTH = 1 + 8 + 8 + 32
MAX_SENDERS = 16  # nonces remembered (GCS sessions of one arena: gcs up, each gcs fly)
_DOMAIN = b"learnfly-command/v1\0"


def command_key(secret: ArenaSecret) -> bytes:
    """The MAC key of the arena's commands (distinct from every role's password)."""
    return hmac.new(secret.value, b"learnfly-arena/command-mac", hashlib.sha256).digest()


def _tag(key: bytes, key_expr: str, nonce: bytes, n: int, payload: bytes) -> bytes:
    msg = _DOMAIN + key_expr.encode() + b"\0" + nonce + struct.pack("<Q", n) + payload
    return hmac.new(key, msg, hashlib.sha256).digest()


class CommandSigner:
    """The GCS side: :meth:`put` signs and publishes one command (under a lock, so that two
    threads' commands reach the FCC in the order of their counters)."""

    def __init__(self, secret: ArenaSecret, nonce: bytes | None = None):
        self._key = command_key(secret)
        self.nonce = os.urandom(8) if nonce is None else nonce
        self._n = 0
        self._lock = threading.Lock()

    def sign(self, key_expr: str, payload: bytes) -> bytes:
        """The attachment of the next command (counts it)."""
        self._n += 1
        return (bytes([VERSION]) + self.nonce + struct.pack("<Q", self._n)
                + _tag(self._key, key_expr, self.nonce, self._n, payload))

    def put(self, publisher, key_expr: str, payload: bytes) -> None:
        with self._lock:
            publisher.put(payload, attachment=self.sign(key_expr, payload))


class CommandVerifier:
    """The FCC side: :meth:`check` gives None for a command of the arena's GCS, else why
    not; :meth:`accepts` checks a Zenoh sample and counts a refusal."""

    def __init__(self, secret: ArenaSecret, max_senders: int = MAX_SENDERS):
        self._key = command_key(secret)
        self._last: OrderedDict[bytes, int] = OrderedDict()
        self._max = max_senders
        self._lock = threading.Lock()
        self.accepted = 0

    def check(self, key_expr: str, payload: bytes, attachment: bytes | None) -> str | None:
        if attachment is None:
            return "unsigned command (no MAC attachment)"
        if len(attachment) != LENGTH or attachment[0] != VERSION:
            return f"malformed MAC attachment ({len(attachment)} bytes)"
        nonce, (n,), tag = attachment[1:9], struct.unpack("<Q", attachment[9:17]), \
            attachment[17:]
        if not hmac.compare_digest(tag, _tag(self._key, key_expr, nonce, n, payload)):
            return "bad MAC (not signed with this arena's secret for this key)"
        with self._lock:
            last = self._last.get(nonce, 0)
            if n <= last:
                return f"replayed command (counter {n}, last accepted {last})"
            self._last[nonce] = n
            self._last.move_to_end(nonce)
            while len(self._last) > self._max:
                self._last.popitem(last=False)
            self.accepted += 1
        return None

    def accepts(self, sample, log: logging.Logger | None, drops: Drops | None = None) -> bool:
        """Whether a Zenoh sample is a command of the arena's GCS; never raises. A refused
        one is counted (reason ``sender``) and logged at most once per second."""
        drops = DROPS if drops is None else drops
        key = "command"
        try:
            key = str(sample.key_expr)[:128]
            att = sample.attachment
            why = self.check(key, bytes(sample.payload.to_bytes()),
                             None if att is None else bytes(att.to_bytes()))
        except Exception as exc:  # noqa: BLE001 - a callback must survive any input
            why = f"{type(exc).__name__}: {exc}"
        if why is None:
            return True
        drops.drop(key, "sender", why, log)
        return False


__all__ = ["CommandSigner", "CommandVerifier", "command_key", "LENGTH", "VERSION"]

"""learnfly.command_auth: the MAC of GCS -> FCC commands. A signed command verifies once;
unsigned, tampered, replayed, another arena's, another vehicle's and malformed ones do not;
the tag is an HMAC-SHA256 recomputed here with hashlib independently."""

from __future__ import annotations

import hashlib
import hmac
import logging
import struct

import pytest

from learnfly import arena_secret, keys
from learnfly import commands as cmds
from learnfly.command_auth import LENGTH, CommandSigner, CommandVerifier, command_key
from learnfly.intake import Drops

KEY = keys.command_key("antx")


@pytest.fixture
def secrets_(tmp_path):
    return (arena_secret.generate(tmp_path / "a.secret"),
            arena_secret.generate(tmp_path / "b.secret"))


def test_the_tag_is_hmac_sha256_of_key_nonce_counter_and_payload(secrets_):
    secret, _ = secrets_
    signer = CommandSigner(secret, nonce=b"\x01" * 8)
    payload = cmds.encode(1.0, cmds.Arm())
    att = signer.sign(KEY, payload)
    assert len(att) == LENGTH == 49 and att[0] == 1 and att[1:9] == b"\x01" * 8
    assert struct.unpack("<Q", att[9:17]) == (1,)
    k = hmac.new(secret.value, b"learnfly-arena/command-mac", hashlib.sha256).digest()
    assert k == command_key(secret) and k.hex() not in {secret.password(r) for r in
                                                        arena_secret.ROLES}
    want = hmac.new(k, b"learnfly-command/v1\0" + KEY.encode() + b"\0" + b"\x01" * 8
                    + struct.pack("<Q", 1) + payload, hashlib.sha256).digest()
    assert att[17:] == want


def test_only_a_fresh_signed_command_of_this_arena_and_vehicle_verifies(secrets_):
    secret, other = secrets_
    signer, verifier = CommandSigner(secret), CommandVerifier(secret)
    p1, p2 = cmds.encode(1.0, cmds.Arm()), cmds.encode(1.1, cmds.Land())
    a1, a2 = signer.sign(KEY, p1), signer.sign(KEY, p2)
    assert verifier.check(KEY, p1, None).startswith("unsigned")
    assert verifier.check(KEY, p1, a1[:-1]).startswith("malformed")
    assert verifier.check(KEY, p1, b"\x02" + a1[1:]).startswith("malformed")
    assert verifier.check(KEY, p2, a1).startswith("bad MAC")  # tampered payload
    assert verifier.check(keys.command_key("adam0"), p1, a1).startswith("bad MAC")
    assert verifier.check(KEY, p1, CommandSigner(other).sign(KEY, p1)).startswith("bad MAC")
    assert verifier.check(KEY, p1, a1) is None
    assert verifier.check(KEY, p1, a1).startswith("replayed")
    assert verifier.check(KEY, p2, a2) is None
    # a second GCS session (its own nonce) is accepted beside the first
    assert verifier.check(KEY, p1, CommandSigner(secret).sign(KEY, p1)) is None
    assert verifier.accepted == 3


def test_a_reordered_older_counter_is_refused_and_senders_are_bounded(secrets_):
    secret, _ = secrets_
    signer, verifier = CommandSigner(secret), CommandVerifier(secret, max_senders=2)
    p = cmds.encode(0.0, cmds.Heartbeat())
    first, second = signer.sign(KEY, p), signer.sign(KEY, p)
    assert verifier.check(KEY, p, second) is None
    assert verifier.check(KEY, p, first).startswith("replayed")
    for _ in range(3):
        assert verifier.check(KEY, p, CommandSigner(secret).sign(KEY, p)) is None
    assert len(verifier._last) == 2


class _Sample:
    def __init__(self, key, payload, attachment):
        self.key_expr, self._p, self._a = key, payload, attachment

    @property
    def payload(self):
        return _Bytes(self._p)

    @property
    def attachment(self):
        return None if self._a is None else _Bytes(self._a)


class _Bytes:
    def __init__(self, b):
        self.b = b

    def to_bytes(self):
        return self.b


def test_accepts_counts_refusals_with_reason_sender_and_never_raises(secrets_, caplog):
    secret, _ = secrets_
    drops = Drops(period=3600.0)
    verifier = CommandVerifier(secret)
    log = logging.getLogger("test-auth")
    p = cmds.encode(0.0, cmds.Land())
    for _ in range(500):
        assert not verifier.accepts(_Sample(KEY, p, None), log, drops)
    assert not verifier.accepts(object(), log, drops)  # not a sample at all
    assert verifier.accepts(_Sample(KEY, p, CommandSigner(secret).sign(KEY, p)), log, drops)
    assert drops.snapshot() == {KEY: {"sender": 500}, "command": {"sender": 1}}
    lines = [r for r in caplog.records if r.name == "test-auth"]
    assert len(lines) == 2  # one per key and reason per period, not 501

"""Acceptance 2, signing: with ``--signing-key`` the GCS link signs what it sends and takes
only correctly signed, fresh frames; unsigned, wrongly signed and replayed frames are
rejected and counted. The API link stays unsigned (MAVSDK has no signing)."""

from __future__ import annotations

import hashlib
import os
import re
import socket
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from fcu_sim.mavlink.signing import timestamp_from_unix  # noqa: E402
from tests.fcu_sim.mavlink.mav import Client  # noqa: E402

INSTANCE = 31
KEY = hashlib.sha256(b"learnfly test passphrase").digest()


def encoder(key: bytes | None, link_id: int = 1) -> mav.MAVLink:
    m = mav.MAVLink(None, 246, 190)
    if key is not None:
        m.signing.secret_key = key
        m.signing.sign_outgoing = True
        m.signing.link_id = link_id
        m.signing.timestamp = timestamp_from_unix(time.time())
    return m


def request(enc: mav.MAVLink, name: str, sysid: int) -> bytes:
    return mav.MAVLink_param_request_read_message(sysid, 1, name.encode(), -1).pack(enc)


def replies(sock: socket.socket, dec: mav.MAVLink, name: str, seconds: float) -> int:
    """PARAM_VALUE replies for ``name`` received within ``seconds``."""
    n = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sock.settimeout(max(0.01, end - time.monotonic()))
        try:
            data = sock.recv(65535)
        except TimeoutError:
            break
        for m in dec.parse_buffer(data) or []:
            if m.get_type() == "PARAM_VALUE" and m.param_id == name:
                n += 1
    return n


@pytest.mark.timeout(60)
def test_signed_accepted_unsigned_wrong_key_and_replay_rejected(fcu_sim, tmp_path):
    key_file = tmp_path / "gcs.key"
    key_file.write_text(KEY.hex() + "\n")
    sim = fcu_sim(INSTANCE, "--no-zenoh", "--speed", "2",
                  "--signing-key", str(key_file))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", sim.ports.gcs))
    fcu = ("127.0.0.1", sim.ports.gcs_bind)
    dec = mav.MAVLink(None, 246, 190)
    dec.signing.secret_key = KEY  # verifies what the fcu sends
    dec.robust_parsing = True
    try:
        sock.settimeout(10.0)
        hb = None
        while hb is None:
            for m in dec.parse_buffer(sock.recv(65535)) or []:
                if m.get_type() == "HEARTBEAT":
                    hb = m
        assert dec.signing.goodsig_count > 0 and dec.signing.badsig_count == 0
        sysid = hb.get_srcSystem()

        good = encoder(KEY)
        sock.sendto(request(good, "MPC_XY_P", sysid), fcu)
        assert replies(sock, dec, "MPC_XY_P", 2.0) == 1  # signed: accepted

        sock.sendto(request(encoder(None), "MPC_Z_P", sysid), fcu)
        assert replies(sock, dec, "MPC_Z_P", 1.0) == 0  # unsigned: rejected

        wrong = encoder(hashlib.sha256(b"not the key").digest())
        sock.sendto(request(wrong, "MPC_Z_P", sysid), fcu)
        assert replies(sock, dec, "MPC_Z_P", 1.0) == 0  # wrong key: rejected

        frame = request(good, "MPC_Z_VEL_P_ACC", sysid)
        sock.sendto(frame, fcu)
        assert replies(sock, dec, "MPC_Z_VEL_P_ACC", 1.5) == 1
        sock.sendto(frame, fcu)  # the same bytes again: a replay
        assert replies(sock, dec, "MPC_Z_VEL_P_ACC", 1.0) == 0

        # the API link is unsigned: MAVSDK-like clients keep working beside it
        api = Client(INSTANCE, port=sim.ports.api)
        assert api.recv("HEARTBEAT", 5.0) is not None
        api.close()
    finally:
        sock.close()
    assert sim.stop() == 0
    summary = re.search(r"gcs link .* signing SigningCounters\((.*)\)", sim.log())
    assert summary, sim.log()
    counts = dict(kv.split("=") for kv in summary.group(1).split(", "))
    assert int(counts["accepted"]) == 2
    assert int(counts["unsigned"]) == 1
    assert int(counts["bad_signature"]) == 1
    assert int(counts["replayed"]) == 1
    assert KEY.hex() not in sim.log()  # the key is never logged

"""The shipped hub configuration (configs/zenoh-hub.json5, issue 17 item 2): what the
authenticated hub (``gcs mocap --secret``) opens, written out; eclipse-zenoh 1.10.2 loads
it, and a hub opened from the file admits the arena's roles and no stranger."""

import json
import time
from pathlib import Path

import pytest
import zenoh

from learnfly import arena_secret
from learnfly.transport import (
    TransportError,
    hub_config,
    open_session,
    session_config,
    write_dictionary,
)
from tests.ports import zenoh_endpoint

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "configs" / "zenoh-hub.json5"
TRUTH = "learnfly/world/antx/truth"


def _shipped() -> dict:
    lines = SHIPPED.read_text().splitlines()
    return json.loads("\n".join(ln for ln in lines if not ln.startswith("//")))


def test_shipped_file_is_the_hub_config(tmp_path):
    secret = arena_secret.generate(tmp_path / "arena.secret")
    assert _shipped() == hub_config(["tcp/192.168.10.1:7447"], "arena.dict")
    # the same config the hub's own session opens (gcs.mocap_process via open_session)
    assert hub_config(["tcp/192.168.10.1:7447"], "arena.dict") == session_config(
        listen=["tcp/192.168.10.1:7447"], allow_remote=True, secret=secret,
        dictionary_file="arena.dict")
    cfg = zenoh.Config.from_file(str(SHIPPED))  # the pinned Zenoh's own parser
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.get_json("access_control/default_permission")) == "deny"
    with pytest.raises(TransportError, match="wildcard"):
        hub_config(["tcp/0.0.0.0:7447"], "arena.dict")


@pytest.mark.timeout(60)
def test_a_hub_opened_from_the_file_admits_roles_not_strangers(tmp_path):
    secret = arena_secret.generate(tmp_path / "arena.secret")
    other = arena_secret.generate(tmp_path / "other.secret")
    dictionary = tmp_path / "arena.dict"
    write_dictionary(secret, str(dictionary))
    assert dictionary.stat().st_mode & 0o077 == 0
    ep = zenoh_endpoint()
    cfg = zenoh.Config.from_file(str(SHIPPED))
    cfg.insert_json5("listen/endpoints", json.dumps([ep]))
    cfg.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(dictionary)))
    hub = zenoh.open(cfg)
    sessions, got = [hub], []
    try:
        gcs = open_session(connect=[ep], secret=secret, role="gcs")
        fcu = open_session(connect=[ep], secret=secret, role="fcu")
        sessions += [gcs, fcu]
        gcs.declare_subscriber(TRUTH, lambda s: got.append(bytes(s.payload.to_bytes())))
        with pytest.raises(TransportError, match="cannot open"):
            open_session(connect=[ep], secret=other, role="fcu", wait=0.5)
        time.sleep(0.3)  # the subscription propagates (wall time decides readiness only)
        deadline = time.monotonic() + 5.0
        while len(got) < 10 and time.monotonic() < deadline:
            fcu.put(TRUTH, b"t")
            time.sleep(0.05)
    finally:
        for s in reversed(sessions):
            s.close()
    assert len(got) >= 10  # fcu -> hub -> gcs, as in the arena

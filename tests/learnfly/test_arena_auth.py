"""The authenticated arena over real Zenoh (issue 15, item 2): a hub with the arena secret
accepts only clients that know it, and lets each role put and read only its own keys."""

import os
import time
from collections import Counter

import pytest

from learnfly import arena_secret
from learnfly.arena_secret import ArenaSecretError
from learnfly.transport import TransportError, check_endpoint, open_session, session_config
from tests.ports import zenoh_endpoint

CMD, STATUS, TRUTH, POSE = ("learnfly/fcc/antx/command", "learnfly/fcc/antx/status",
                            "learnfly/world/antx/truth", "learnfly/mocap/antx/pose")


def test_loopback_is_parsed_not_prefixed():
    port = zenoh_endpoint().rsplit(":", 1)[1]  # nothing is opened: any port would do
    for host in ("127.0.0.1", "127.3.4.5", "[::1]", "localhost"):
        ok = f"tcp/{host}:{port}"
        assert check_endpoint(ok) == ok
    for host in ("127.evil.example", "127.0.0.1.nip.io", "10.0.0.1", "localhost.example"):
        bad = f"tcp/{host}:{port}"
        with pytest.raises(TransportError, match="not on loopback"):
            check_endpoint(bad)


def test_secret_file_rules(tmp_path):
    s = arena_secret.generate(tmp_path / "arena.secret")
    assert oct(os.stat(s.path).st_mode & 0o777) == "0o600" and len(s.value) == 32
    assert "value" not in repr(s) and s.value.hex() not in repr(s)
    assert s.password("gcs") != s.password("fcc") and len(s.password("fcu")) == 64
    with pytest.raises(FileExistsError):
        arena_secret.generate(s.path)
    os.chmod(s.path, 0o644)
    with pytest.raises(ArenaSecretError, match="chmod 600"):
        arena_secret.load(s.path)
    bad = tmp_path / "bad"
    bad.write_text("not hex\n")
    os.chmod(bad, 0o600)
    with pytest.raises(ArenaSecretError, match="64 hex digits"):
        arena_secret.load(bad)
    with pytest.raises(ArenaSecretError, match="cannot read"):
        arena_secret.load(tmp_path / "missing")
    with pytest.raises(ArenaSecretError, match="role"):
        s.password("hub")


def test_config_never_shows_the_password(tmp_path):
    s = arena_secret.generate(tmp_path / "arena.secret")
    ep = zenoh_endpoint()
    cfg = session_config(connect=[ep], secret=s, role="fcc")
    assert cfg["transport"]["auth"]["usrpwd"] == {"user": "fcc", "password": s.password("fcc")}
    from learnfly.transport import redacted
    assert s.password("fcc") not in redacted(cfg)
    with pytest.raises(TransportError, match="role"):
        session_config(connect=[ep], secret=s, role=None)


@pytest.mark.timeout(60)
def test_hub_refuses_strangers_and_enforces_roles(tmp_path):
    ep = zenoh_endpoint()
    secret = arena_secret.generate(tmp_path / "arena.secret")
    other = arena_secret.generate(tmp_path / "other.secret")
    got: Counter = Counter()

    def counter(who):
        return lambda s: got.update([f"{who} {s.key_expr} {bytes(s.payload.to_bytes()).decode()}"])

    hub = open_session(listen=[ep], secret=secret)
    sessions = [hub]
    try:
        hub.declare_subscriber("learnfly/**", counter("hub"))
        gcs = open_session(connect=[ep], secret=secret, role="gcs")
        fcc = open_session(connect=[ep], secret=secret, role="fcc")
        fcu = open_session(connect=[ep], secret=secret, role="fcu")
        sessions += [gcs, fcc, fcu]
        for k in (TRUTH, STATUS, POSE):
            gcs.declare_subscriber(k, counter("gcs"))
        for k in (CMD, POSE, TRUTH):  # truth is not the FCC's to read: denied
            fcc.declare_subscriber(k, counter("fcc"))
        # a stranger: no secret, or another arena's, cannot open a link at all
        for bad in (None, other):
            t0 = time.monotonic()
            with pytest.raises(TransportError, match="cannot open"):
                open_session(connect=[ep], secret=bad, role="gcs" if bad else None, wait=0.5)
            print(f"stranger ({'no secret' if bad is None else 'wrong secret'}) refused "
                  f"after {time.monotonic() - t0:.1f} s")
        # an insider in the wrong role: the FCC's credentials cannot command, a GCS cannot
        # publish poses nor truth
        rogue_fcc = open_session(connect=[ep], secret=secret, role="fcc")
        rogue_gcs = open_session(connect=[ep], secret=secret, role="gcs")
        sessions += [rogue_fcc, rogue_gcs]
        time.sleep(0.5)  # declarations propagate (wall time only decides readiness here)
        for _ in range(20):
            gcs.put(CMD, b"ok")
            fcu.put(TRUTH, b"ok")
            fcc.put(STATUS, b"ok")
            hub.put(POSE, b"ok")
            rogue_fcc.put(CMD, b"evil")
            rogue_gcs.put(POSE, b"evil")
            rogue_gcs.put(TRUTH, b"evil")
            fcu.put(CMD, b"evil")
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not (
                got[f"fcc {CMD} ok"] == 20 and got[f"gcs {STATUS} ok"] == 20
                and got[f"gcs {TRUTH} ok"] == 20 and got[f"fcc {POSE} ok"] == 20):
            time.sleep(0.05)
        time.sleep(0.3)
    finally:
        for s in reversed(sessions):
            s.close()
    print(dict(sorted(got.items())))
    assert got[f"fcc {CMD} ok"] == 20 and got[f"fcc {POSE} ok"] == 20
    assert got[f"gcs {TRUTH} ok"] == 20 and got[f"gcs {STATUS} ok"] == 20
    assert got[f"gcs {POSE} ok"] == 20 and got[f"hub {CMD} ok"] == 20
    assert not [k for k in got if "evil" in k], got
    assert not [k for k in got if k.startswith(f"fcc {TRUTH}")], got

"""Issue 15 acceptance: an authenticated arena over three real processes in lockstep. With the arena
secret the GCS flies; a foreign Zenoh session without it (as a client, as a peer, or with
another arena's secret) cannot open a link, so its commands never reach the FCC (the vehicle
does not move) and it receives no truth; a session with the secret but the FCC's role cannot
command either (access control on the hub)."""

import json
import threading
from contextlib import contextmanager

import numpy as np
import pytest

from learnfly import arena_secret, keys
from learnfly import commands as cmds
from learnfly.transport import TransportError, open_session
from tests.arena_kit import gcs_still_flies, hovering_lockstep

HOVER = np.array([0.0, 0.0, -2.0])
AWAY = [1.5, 0.0, -2.0]


@contextmanager
def _closing(sessions: list):
    try:
        yield
    finally:
        for s in sessions:
            s.close()


def _raw_peer(endpoint: str):
    """A plain Zenoh peer pointed at the hub, no credentials (what an intruder would try)."""
    import zenoh

    cfg = {"mode": "peer", "connect": {"endpoints": [endpoint], "timeout_ms": 1000},
           "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}
    try:
        return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))
    except Exception:  # noqa: BLE001 - refused: the best outcome
        return None


@pytest.mark.timeout(240)
def test_only_the_secret_flies_the_arena(tmp_path, arena_ports):
    zenoh = arena_ports.endpoint
    other = arena_secret.generate(tmp_path / "other.secret")
    heard = {"peer": 0, "rogue": 0}
    lock = threading.Lock()

    def count(who):
        def cb(sample):
            with lock:
                heard[who] += 1
        return cb

    strangers = []
    with hovering_lockstep(tmp_path, arena_ports, HOVER, settle=6.0) as link, \
            _closing(strangers):
        node = link.node
        secret = arena_secret.load(link.launcher.secret)
        # strangers: a client without the secret, one with another arena's secret
        for bad in (None, other):
            with pytest.raises(TransportError, match="cannot open"):
                open_session(connect=[zenoh], secret=bad, role="gcs" if bad else None,
                             wait=1.0)
        peer = _raw_peer(zenoh)  # a peer's session opens even without a link: it is alone
        rogue = open_session(connect=[zenoh], secret=secret, role="fcc")  # wrong role
        strangers.extend(s for s in (peer, rogue) if s is not None)
        for who, s in (("peer", peer), ("rogue", rogue)):
            if s is not None:
                s.declare_subscriber(keys.truth_key("antx"), count(who))
        t0 = link.now()
        while link.now() < t0 + 3.0:
            for s in strangers:
                t = link.now()
                s.put(keys.command_key("antx"), cmds.encode(t, cmds.Goto(position=AWAY,
                                                                          yaw=0.0)))
                s.put(keys.command_key("antx"), cmds.encode(t, cmds.Land()))
            link.advance(0.1)
        _, p = link.frames_since(t0)
        dev = float(np.max(np.linalg.norm(p - HOVER, axis=1)))
        st = dict(node.status)
        print(f"\nstrangers for 3 s (peer session opened: {peer is not None}): vehicle within "
              f"{100 * dev:.1f} cm of the hover point, FCC {st.get('state')} / "
              f"{st.get('fcu_mode')}, truth heard by the peer {heard['peer']}, by the "
              f"fcc-role session {heard['rogue']}, GCS truth {node.truth_count}")
        assert dev < 0.10 and st.get("state") == "goto" and st.get("fcu_mode") == "OFFBOARD"
        assert heard == {"peer": 0, "rogue": 0}
        gcs_still_flies(link, AWAY)  # the GCS with the secret still flies
    hub_log = (tmp_path / "run" / "mocap.log").read_text()
    assert "Traceback" not in hub_log

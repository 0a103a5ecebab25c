"""Issue 15 acceptance: an authenticated arena over three real processes. With the arena
secret the GCS flies; a foreign Zenoh session without it (as a client, as a peer, or with
another arena's secret) cannot open a link, so its commands never reach the FCC (the vehicle
does not move) and it receives no truth; a session with the secret but the FCC's role cannot
command either (access control on the hub)."""

import json
import threading

import numpy as np
import pytest

from gcs.arena import load_arena
from gcs.launcher import Launcher
from gcs.process import GcsNode, ZenohLink
from learnfly import arena_secret, keys
from learnfly import commands as cmds
from learnfly.transport import TransportError, open_session
from tests.sim_wait import until

SPEED = 2.0
HOVER = np.array([0.0, 0.0, -2.0])
AWAY = [1.5, 0.0, -2.0]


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
    secret = arena_secret.generate(tmp_path / "arena.secret")
    other = arena_secret.generate(tmp_path / "other.secret")
    launcher = Launcher(tmp_path, "antx", speed=SPEED, secret=secret.path,
                        **arena_ports.launcher_kw())
    node = GcsNode(load_arena("flyart"), "antx", speed=SPEED, connect=[zenoh],
                   secret=secret.path)
    heard = {"peer": 0, "rogue": 0}
    lock = threading.Lock()

    def count(who):
        def cb(sample):
            with lock:
                heard[who] += 1
        return cb

    strangers = []
    try:
        launcher.start()
        node.start()
        for _ in range(60):
            if node.wait_for_vehicle(1.0):
                break
            launcher.check()
        assert node.wait_for_vehicle(1.0), "no truth / FCC status in the authenticated arena"
        link = ZenohLink(node)
        link.advance(1.0)
        link.command(cmds.Arm())
        assert until(link, link.armed, 10.0)
        link.command(cmds.Takeoff(altitude=2.0))
        assert until(link, lambda: link.flying() and link.mode() == "AUTO_LOITER", 20.0)
        link.command(cmds.Goto(position=HOVER.tolist(), yaw=0.0))
        link.advance(6.0)
        assert link.mode() == "OFFBOARD"
        # strangers: a client without the secret, one with another arena's secret
        for bad in (None, other):
            with pytest.raises(TransportError, match="cannot open"):
                open_session(connect=[zenoh], secret=bad, role="gcs" if bad else None,
                             wait=1.0)
        peer = _raw_peer(zenoh)  # a peer's session opens even without a link: it is alone
        rogue = open_session(connect=[zenoh], secret=secret, role="fcc")  # wrong role
        strangers = [s for s in (peer, rogue) if s is not None]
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
        # the GCS with the secret still flies
        link.command(cmds.Goto(position=AWAY, yaw=0.0))
        link.advance(6.0)
        _, p = link.frames_since(link.now() - 1.0)
        err = float(np.max(np.linalg.norm(p - AWAY, axis=1)))
        print(f"the GCS's goto {AWAY}: within {100 * err:.1f} cm after 6 s")
        assert err < 0.10
        link.command(cmds.Land())
        assert until(link, lambda: not link.flying(), 20.0)
    finally:
        for s in strangers:
            s.close()
        node.close()
        launcher.stop()
    hub_log = (tmp_path / "mocap.log").read_text()
    assert "Traceback" not in hub_log

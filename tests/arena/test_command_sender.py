"""Issue 15, item 2, "the FCC also checks the sender of each command", over three real
processes in a lockstep arena with the arena secret and real second Zenoh sessions:
sessions that the hub admits (a gcs-role session without the command MAC key, as with a
leaked password; an fcc-role session that records the GCS's signed commands for a gcs-role
one to replay) publish unsigned, forged, replayed and other-vehicle commands while the
vehicle hovers. The FCC drops and counts every one (reason ``sender``, logged at most once a
second), the vehicle does not move, and the GCS's own commands still fly it. Lockstep, so
that a loaded host cannot change the flight (free-running at --speed 2 with load 10 on 2
cores it lost the arena); the dropped commands are not counted as the GCS's, so the
lockstep count holds."""

import os
import threading

import numpy as np
import pytest

from gcs.arena import load_arena
from gcs.launcher import Launcher
from gcs.lockstep_link import ArenaClock, LockstepLink, physics_dt
from gcs.process import GcsNode
from learnfly import arena_secret, keys
from learnfly import commands as cmds
from learnfly.command_auth import CommandSigner
from learnfly.transport import open_session
from tests.arena_kit import gcs_still_flies
from tests.sim_wait import until

SPEED = 1.0  # once the lockstep releases the arena (the landing at the end)
HOVER = np.array([0.0, 0.0, -2.0])
AWAY = [1.5, 0.0, -2.0]
KEY = keys.command_key("antx")


@pytest.mark.timeout(240)
def test_the_fcc_drops_commands_without_the_gcs_mac(tmp_path, arena_ports):
    zenoh = arena_ports.endpoint
    secret = arena_secret.generate(tmp_path / "arena.secret")
    launcher = Launcher(tmp_path, "antx", speed=SPEED, secret=secret.path, lockstep=True,
                        **arena_ports.launcher_kw())
    node = GcsNode(load_arena("flyart"), "antx", speed=SPEED, connect=[zenoh],
                   secret=secret.path)
    recorded, lock = [], threading.Lock()

    def record(sample):
        att = sample.attachment
        with lock:
            recorded.append((bytes(sample.payload.to_bytes()),
                             None if att is None else bytes(att.to_bytes())))

    sessions, clock = [], None
    try:
        launcher.start()
        node.heartbeat = False  # the grants are the GCS's sign of life
        node.start()
        clock = ArenaClock(node._session, physics_dt("antx"), watch=launcher.check)
        clock.add(node)
        link = LockstepLink(node, clock, watch=launcher.check)
        clock.wait_ready(90.0)
        # admitted by the hub: a gcs-role session (it may put commands) and an fcc-role one
        # (it may read them); neither signs with the command key
        rogue_gcs = open_session(connect=[zenoh], secret=secret, role="gcs")
        rogue_fcc = open_session(connect=[zenoh], secret=secret, role="fcc")
        sessions = [rogue_gcs, rogue_fcc]
        rogue_fcc.declare_subscriber(KEY, record)
        link.advance(1.0)
        link.command(cmds.Arm())
        assert until(link, link.armed, 10.0)
        link.command(cmds.Takeoff(altitude=2.0))
        assert until(link, lambda: link.flying() and link.mode() == "AUTO_LOITER", 20.0)
        link.command(cmds.Goto(position=HOVER.tolist(), yaw=0.0))
        link.advance(6.0)
        assert link.mode() == "OFFBOARD"
        with lock:
            replays = [r for r in recorded if r[1] is not None]
        assert len(replays) == 3, len(replays)  # the GCS's arm, take-off and goto, signed
        before = dict(node.status).get("dropped", {}).get(KEY, {}).get("sender", 0)
        other = CommandSigner(secret)  # a valid MAC, but for another vehicle's key
        sent, t0 = 0, link.now()
        while link.now() < t0 + 3.0:
            t = link.now()
            for cmd in (cmds.Goto(position=AWAY, yaw=0.0), cmds.Land()):
                payload = cmds.encode(t, cmd)
                rogue_gcs.put(KEY, payload)  # unsigned
                rogue_gcs.put(KEY, payload, attachment=b"\x01" + os.urandom(48))  # forged
                rogue_gcs.put(KEY, payload,
                              attachment=other.sign(keys.command_key("antx_9"), payload))
                sent += 3
            link.advance(0.1)
        for payload, att in replays:  # replayed: each was accepted once already
            rogue_gcs.put(KEY, payload, attachment=att)
            sent += 1

        def dropped() -> int:
            return dict(node.status).get("dropped", {}).get(KEY, {}).get("sender", 0) - before

        assert until(link, lambda: dropped() >= sent, 5.0), (dropped(), sent)
        _, p = link.frames_since(t0)
        dev = float(np.max(np.linalg.norm(p - HOVER, axis=1)))
        st = dict(node.status)
        fcc_log = (tmp_path / "fcc.log").read_text()
        lines = sum("sender" in ln and "dropped" in ln for ln in fcc_log.splitlines())
        print(f"\n{sent} foreign commands ({len(replays)} replays) in 3 s of sim time: "
              f"{dropped()} dropped with reason 'sender', {lines} FCC log lines; vehicle "
              f"within {100 * dev:.1f} cm of the hover point, FCC {st.get('state')} / "
              f"{st.get('fcu_mode')}")
        assert dropped() == sent
        assert dev < 0.10 and st.get("state") == "goto" and st.get("fcu_mode") == "OFFBOARD"
        assert 1 <= lines <= 10  # rate-limited: one line per key and reason per second
        gcs_still_flies(link, AWAY)  # the GCS, signed, still flies
    finally:
        for s in sessions:
            s.close()
        if clock is not None:
            clock.close()
        node.close()
        launcher.stop()
    assert "Traceback" not in (tmp_path / "fcc.log").read_text()

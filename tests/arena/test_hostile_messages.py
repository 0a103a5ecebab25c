"""Issue 15 acceptance: each single hostile message of the issue, sent from a foreign Zenoh
session while the vehicle hovers over three real processes (``gcs mocap``, ``fcu-sim``,
``fcc``) in an open arena (no secret: the attack of the issue): the FCC stays alive and
streams its status, the vehicle stays within 10 cm of its hover point, the drop is counted
(the FCC's status ``dropped`` / ``rejected_commands`` / ``pose_guard``, or the GCS's drops).
The table is printed (run with ``-s``)."""

import json
import math
import struct

import numpy as np
import pytest

from learnfly import commands as cmds
from learnfly import keys
from learnfly import messages as msg
from learnfly.intake import DROPS
from learnfly.payloads import TRUTH, PayloadError, decode, encode
from learnfly.transport import open_session
from tests.arena_kit import hovering

SPEED = 1.0  # free-running: at 2 the FCU failed safe once with two CPU hogs beside the suite
HOVER = np.array([0.0, 0.0, -2.0])
Q = (1.0, 0.0, 0.0, 0.0)
CMD, POSE, TRUTH_KEY = keys.command_key("antx"), keys.mocap_key("antx"), keys.truth_key("antx")


def _json(t, **body) -> bytes:
    return json.dumps({"v": 1, "t": t, **body}).encode()


def _table(t, **over) -> bytes:
    fields = {"cmd": "table", "t_ilc": 0.05, "U": [[0.0, 0.0], [0.0, 0.0]], "start": t + 1.0,
              "interpolation": "zoh", "hold_down": -2.0, "yaw": 0.0, "iteration": 0}
    text = json.dumps({"v": 1, "t": t, **fields})
    for k, v in over.items():  # raw JSON text: 1e999, NaN, -Infinity as an attacker types
        text = text.replace(f'"{k}": {json.dumps(fields[k])}', f'"{k}": {v}')
    return text.encode()


def _mocap(tc, p=HOVER, q=Q, valid=1) -> bytes:
    return encode(msg.MOCAP, capture_time=tc, position=list(p), quaternion=list(q), valid=valid)


def _truth(t) -> bytes:
    return encode(TRUTH, t=t, position=list(HOVER), quaternion=list(Q), velocity=[0, 0, 0],
                  rates=[0, 0, 0], flags=0)


# (name, key, payload of the sim time t, where the drop is counted)
HOSTILE = [
    ("table iteration 1e999", CMD, lambda t: _table(t, iteration="1e999"), "fcc"),
    ("table start NaN", CMD, lambda t: _table(t, start="NaN"), "fcc"),
    ("table start -inf", CMD, lambda t: _table(t, start="-Infinity"), "fcc"),
    ('goto yaw "abc"', CMD, lambda t: _json(t, cmd="goto", position=[0, 0, -2], yaw="abc"),
     "fcc"),
    ("goto yaw NaN", CMD, lambda t: _json(t, cmd="goto", position=[0, 0, -2]).replace(
        b"}", b', "yaw": NaN}'), "fcc"),
    ("goto [30, 0, -2] (outside)", CMD, lambda t: _json(t, cmd="goto", position=[30, 0, -2],
                                                        yaw=0.0), "fcc"),
    ("goto [0, 0, 0.5] (floor)", CMD, lambda t: _json(t, cmd="goto", position=[0, 0, 0.5],
                                                      yaw=0.0), "fcc"),
    ("command from the future", CMD, lambda t: _json(t + 1000, cmd="land"), "fcc"),
    ("command unknown field", CMD, lambda t: _json(t, cmd="land", now=True), "fcc"),
    ("command binary garbage", CMD, lambda t: bytes(range(256)) * 4, "fcc"),
    ("mocap capture_time +inf", POSE, lambda t: _mocap(math.inf), "fcc"),
    ("mocap far future (+1000 s)", POSE, lambda t: _mocap(t + 1000), "fcc"),
    ("mocap distant past (-100 s)", POSE, lambda t: _mocap(max(t - 100, 0.0)), "fcc"),
    ("mocap NaN position", POSE, lambda t: _mocap(t, p=[math.nan, 0, -2]), "fcc"),
    ("mocap spoofed +1 m", POSE, lambda t: _mocap(t, p=HOVER + [1.0, 0, 0]), "guard"),
    ("mocap garbage", POSE, lambda t: b"\x07" * 40, "fcc"),
    ("truth far future (+1000 s)", TRUTH_KEY, lambda t: _truth(t + 1000), "gcs"),
    ("truth t = +inf", TRUTH_KEY, lambda t: _truth(math.inf), "gcs"),
]


def _fcc_drops(status) -> int:
    d = status.get("dropped", {})
    return sum(sum(v.values()) for v in d.values()) + int(status.get("rejected_commands", 0))


def _guard_flags(status) -> int:
    return sum(status.get("pose_guard", {}).get("flags", {}).values())


def _attack(node, link, launcher, attacker) -> tuple[float, list]:
    """Each hostile message of the table from ``attacker`` while hovering: (the hover
    deviation before, one row per message)."""
    link.advance(1.0)
    _, p = link.frames_since(link.now() - 2.0)
    base = float(np.max(np.linalg.norm(p - HOVER, axis=1)))
    rows = []
    for name, key, payload, where in HOSTILE:
        before = (_fcc_drops(node.status), _guard_flags(node.status), DROPS.total)
        t0 = link.now()
        attacker.put(key, payload(t0))
        link.advance(1.5)
        st = node.status
        after = (_fcc_drops(st), _guard_flags(st), DROPS.total)
        _, p = link.frames_since(t0)
        dev = float(np.max(np.linalg.norm(p - HOVER, axis=1)))
        counted = {"fcc": after[0] - before[0], "guard": after[1] - before[1],
                   "gcs": after[2] - before[2]}
        rows.append((name, node.status_time - t0, st.get("state"), st.get("fcu_mode"),
                     dev, counted[where], where, len(p)))
        launcher.check()  # every process alive
    return base, rows


@pytest.mark.timeout(240)
def test_single_hostile_messages_while_hovering(tmp_path, arena_ports):
    with hovering(tmp_path, arena_ports, HOVER, SPEED) as (node, link, launcher):
        attacker = open_session(connect=[arena_ports.endpoint])  # foreign: no secret needed
        try:
            base, rows = _attack(node, link, launcher, attacker)
        finally:
            attacker.close()
    print(f"\nhover deviation before the attack: {100 * base:.1f} cm")
    print(f"{'hostile message':30s} {'status age':>10s} {'fcc state':>9s} {'fcu mode':>9s} "
          f"{'max dev':>8s} {'counted':>8s} (where)  frames")
    for name, age, state, mode, dev, n, where, nf in rows:
        print(f"{name:30s} {age:9.2f}s {state!s:>9s} {mode!s:>9s} {100 * dev:7.1f}cm "
              f"{n:8d} ({where})  {nf}")
    assert len(rows) == len(HOSTILE)
    for name, age, state, mode, dev, n, where, nf in rows:
        assert age > 1.0, f"{name}: the FCC's status went stale"  # streamed after the message
        assert state == "goto" and mode == "OFFBOARD", f"{name}: {state} / {mode}"
        assert dev < 0.10, f"{name}: the vehicle moved {100 * dev:.1f} cm"
        assert n >= 1, f"{name}: the drop was not counted ({where})"
        assert nf > 75, f"{name}: only {nf} mocap frames in 1.5 s (100 Hz: 150)"


def test_payload_builders_are_what_they_say():
    t = 10.0
    assert b"1e999" in _table(t, iteration="1e999") and b"NaN" in _table(t, start="NaN")
    with pytest.raises(cmds.CommandError):
        cmds.decode(_table(t, start="-Infinity"))
    cmds.decode(_table(t))  # the untouched table is valid
    assert decode(_mocap(t))[1]["capture_time"] == t  # the builders' layout is the schema's
    assert struct.unpack_from("<d", _mocap(math.inf), 2)[0] == math.inf
    assert struct.unpack_from("<d", _truth(math.inf), 2)[0] == math.inf
    with pytest.raises(PayloadError, match="capture_time"):
        decode(_mocap(math.inf))

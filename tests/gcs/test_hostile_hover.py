"""The single hostile messages of issue 15, sent while hovering in the in-process arena
through the decode path a process shell uses (``learnfly.commands.receive`` /
``learnfly.messages.receive`` with the receiver's clock, then the FCC core): each one is
dropped or refused and counted, the FCC keeps streaming, the vehicle stays within 10 cm of
its hover point (judged in sim time)."""

import json
import math

import numpy as np
import pytest

from gcs.inprocess import InProcessArena
from learnfly import commands as cmds
from learnfly import messages as msg
from learnfly.commands import CommandError
from learnfly.intake import Drops
from learnfly.payloads import encode

HOVER = [0.5, -0.5, -2.0]


class Sample:
    def __init__(self, raw: bytes, key: str):
        self.key_expr, self.payload, self._raw = key, self, raw

    def to_bytes(self) -> bytes:
        return self._raw


def _cmd(t: float, body: str) -> bytes:
    return f'{{"v": 1, "t": {t!r}, {body}}}'.encode()


def _mocap(tc: float, position=(0.0, 0.0, -2.0), valid=1) -> bytes:
    return encode(msg.MOCAP, capture_time=tc, position=position,
                  quaternion=(1.0, 0, 0, 0), valid=valid)


HOSTILE = {  # name -> (key, payload at sim time t)
    "table iteration 1e999": ("command", lambda t: _cmd(t, '"cmd": "table", "t_ilc": 0.05, '
                              f'"U": [[0, 0]], "start": {t + 1!r}, "iteration": 1e999')),
    "table start NaN": ("command", lambda t: _cmd(t, '"cmd": "table", "t_ilc": 0.05, '
                        '"U": [[0, 0]], "start": NaN')),
    "table start -inf": ("command", lambda t: _cmd(t, '"cmd": "table", "t_ilc": 0.05, '
                         '"U": [[0, 0]], "start": -Infinity')),
    "goto yaw 'abc'": ("command", lambda t: _cmd(t, '"cmd": "goto", "position": [0, 0, -2], '
                       '"yaw": "abc"')),
    "goto yaw NaN": ("command", lambda t: _cmd(t, '"cmd": "goto", "position": [0, 0, -2], '
                     '"yaw": NaN')),
    "goto [30, 0, -2]": ("command", lambda t: _cmd(t, '"cmd": "goto", '
                         '"position": [30, 0, -2]')),
    "goto into the floor": ("command", lambda t: _cmd(t, '"cmd": "goto", '
                            '"position": [0.5, -0.5, 0.5]')),
    "table out of the arena": ("command", lambda t: _cmd(t, json.dumps(
        {"cmd": "table", "t_ilc": 0.05, "U": [[0.5, -0.5], [9.0, -0.5]], "start": t})[1:-1])),
    "command from the future": ("command", lambda t: _cmd(t + 1e6, '"cmd": "land"')),
    "mocap capture_time +inf": ("mocap", lambda t: _mocap(math.inf)),
    "mocap far-future stamp": ("mocap", lambda t: _mocap(t + 1e6)),
    "mocap position NaN": ("mocap", lambda t: _mocap(t, (math.nan, 0.0, -2.0))),
}


@pytest.fixture(scope="module")
def hovering():
    a = InProcessArena("antx", seed=4)
    a.run(1.0)
    a.command(cmds.Arm())
    a.command(cmds.Takeoff(altitude=2.0))
    assert a.run_until(lambda s: s.truth.position[2] < -1.9, 20.0)
    a.command(cmds.Goto(position=HOVER))
    a.run(6.0)
    return a


def test_each_hostile_message_while_hovering(hovering, capsys):
    a = hovering
    drops = Drops()
    a.fcc.drops = drops
    rows = []
    for name, (kind, make) in HOSTILE.items():
        before = (drops.total, a.fcc.rejected_commands, len(a.fcc.sent))
        t = a.sim.t
        key = "fcc/antx/command" if kind == "command" else "mocap/antx/pose"
        sample = Sample(make(t), f"learnfly/{key}")
        if kind == "command":
            got = cmds.receive(sample, None, now=t, drops=drops)
            if got is not None:
                with pytest.raises(CommandError):
                    a.fcc.on_command(t, got[1])
        else:
            m = msg.receive(sample, msg.decode_mocap, "mocap", None, now=t, drops=drops)
            assert m is None
        errs = []
        for _ in range(20):  # 1 s of sim time after the message
            a.run(0.05)
            errs.append(a.horizontal_error(HOVER))
        counted = drops.total - before[0] + a.fcc.rejected_commands - before[1]
        streamed = len(a.fcc.sent) - before[2]
        status = a.fcc.status()
        rows.append((name, counted, max(errs), streamed, status["state"]))
        assert counted == 1, name
        assert status["state"] == "goto" and streamed >= 19, name  # 20 Hz on
        assert max(errs) < 0.10, name
        assert abs(a.truth.position[2] - HOVER[2]) < 0.10, name
    with capsys.disabled():
        for r in rows:
            print(f"  {r[0]:<26} counted {r[1]}  max horizontal error {100 * r[2]:.1f} cm  "
                  f"set-points in 1 s {r[3]}  FCC state {r[4]}")
    assert np.isfinite(a.sim.t)

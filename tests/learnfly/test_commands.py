"""Typed GCS -> FCC commands: round trip on the wire, and every rule refused with a reason."""

import math

import numpy as np
import pytest

from learnfly import commands as cmds
from learnfly.commands import CommandError


@pytest.mark.parametrize("cmd", [
    cmds.Heartbeat(), cmds.Arm(), cmds.Disarm(), cmds.Hold(), cmds.Land(),
    cmds.Takeoff(altitude=1.5), cmds.Goto(position=[1.0, -0.5, -2.0], yaw=0.3),
    cmds.Table(t_ilc=0.05, U=np.column_stack([np.linspace(0, 1, 5), np.zeros(5)]), start=3.25,
               interpolation="linear", hold_down=-2.0, yaw=0.1, iteration=2),
    cmds.SelectController(name="l1"),
])
def test_round_trip(cmd):
    t, back = cmds.decode(cmds.encode(12.5, cmd))
    assert t == 12.5 and type(back) is type(cmd)
    for name, value in cmds.to_dict(cmd).items():
        np.testing.assert_array_equal(cmds.to_dict(back)[name], value)


def test_a_table_is_a_frozen_copy():
    U = np.zeros((3, 2))
    table = cmds.Table(t_ilc=0.05, U=U, start=0.0)
    U[0, 0] = 5.0
    assert table.U[0, 0] == 0.0 and not table.U.flags.writeable


@pytest.mark.parametrize(("wire", "message"), [
    ({"cmd": "fly"}, "unknown command 'fly'"),
    ({"cmd": ["goto"]}, "unknown command"),
    ({"cmd": "goto"}, "position"),
    ({"cmd": "goto", "position": [1.0, math.nan, -2.0]}, r"position\[1\]"),
    ({"cmd": "goto", "position": [1.0, 0.0]}, "3 NED numbers"),
    ({"cmd": "goto", "position": "abc"}, "3 NED numbers"),
    ({"cmd": "goto", "position": [0, 0, -2], "yaw": "abc"}, "yaw = 'abc', must be a number"),
    ({"cmd": "goto", "position": [0, 0, -2], "yaw": math.nan}, "yaw"),
    ({"cmd": "goto", "position": [0, 0, -2], "speed": 3}, r"unknown fields \['speed'\]"),
    ({"cmd": "takeoff", "altitude": 50.0}, r"in \[0.2, 10\]"),
    ({"cmd": "takeoff", "altitude": True}, "must be a number"),
    ({"cmd": "table", "t_ilc": -1, "U": [[0, 0]], "start": 0}, "t_ilc"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 0]], "start": -math.inf}, "start"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 0]], "start": 0, "iteration": 1e999},
     "iteration"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 0]], "start": 0, "iteration": 1.5}, "iteration"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 0, 0, 0]], "start": 0}, "shape"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, "a"]], "start": 0}, "table of numbers"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 1e30]], "start": 0}, "beyond"),
    ({"cmd": "table", "t_ilc": 0.05, "U": [[0, 0]], "start": 0, "interpolation": "cubic"},
     "interpolation"),
    ({"cmd": "controller", "name": 7}, "controller name"),
])
def test_bad_commands_are_refused_with_a_reason(wire, message):
    with pytest.raises(CommandError, match=message):
        cmds.from_dict(wire)


@pytest.mark.parametrize("raw", [b"", b"\xff\xfe", b"[1, 2]", b'{"v": 1, "t": 1}',
                                 b'{"v": 2, "t": 0, "cmd": "arm"}',
                                 b'{"v": 1, "t": "now", "cmd": "arm"}'])
def test_undecodable_payloads_are_refused(raw):
    with pytest.raises(CommandError):
        cmds.decode(raw)

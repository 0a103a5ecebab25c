"""FCC core: set-point tables, command handling, streaming rates, GCS-loss behaviour."""


import numpy as np
import pytest

from fcc import actions as act
from fcc.core import FccConfig, FccCore, FcuDigest
from fcc.setpoint_table import SetpointTable
from learnfly import commands as cmds
from learnfly.commands import CommandError


def test_table_zoh_and_linear():
    U = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]])
    zoh = SetpointTable(0.05, U, start=10.0)
    assert zoh.value(9.0) == pytest.approx([0, 0, -2.0])
    assert zoh.value(10.049) == pytest.approx([0, 0, -2.0])
    assert zoh.value(10.05) == pytest.approx([1, 2, -2.0])
    assert zoh.value(11.0) == pytest.approx([2, 4, -2.0])  # holds the last value
    lin = SetpointTable(0.05, U, start=10.0, interpolation="linear")
    assert lin.value(10.025) == pytest.approx([0.5, 1.0, -2.0])
    assert zoh.index(10.07) == 1 and zoh.duration == pytest.approx(0.1)
    with pytest.raises(ValueError, match="NaN"):
        SetpointTable(0.05, np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        SetpointTable(0.05, np.zeros((3, 4)))


def _core():
    core = FccCore(FccConfig("antx", "antx"))
    core.on_fcu(0.0, FcuDigest(armed=True, in_air=True, mode="OFFBOARD",
                               position=np.array([0.0, 0.0, -2.0])))
    return core


def _run(core, t0, t1, dt=0.01, gcs=True):
    out = []
    t = t0
    while t < t1 - 1e-9:
        if gcs and int(t / 0.1) != int((t - dt) / 0.1):
            core.on_command(t, cmds.Heartbeat())
        core.on_mocap(t, t, np.array([0.0, 0.0, -2.0]), np.array([1.0, 0, 0, 0]))
        out.extend((t, a) for a in core.step(t))
        t += dt
    return out


def test_vision_forwarded_at_100hz_and_setpoints_streamed_at_20hz():
    core = _core()
    core.on_command(0.0, cmds.Goto(position=[1.0, 0.0, -2.0]))
    actions = _run(core, 0.0, 2.0, dt=0.0025)
    kinds = [type(a) for _, a in actions]
    assert kinds.count(act.VisionPose) == pytest.approx(200, abs=2)
    assert kinds.count(act.PositionSetpoint) == pytest.approx(40, abs=1)
    # OFFBOARD is requested once, after the first set-point of the stream
    assert kinds.count(act.StartOffboard) == 1
    assert kinds.index(act.PositionSetpoint) < kinds.index(act.StartOffboard)
    sp = next(a for _, a in actions if isinstance(a, act.PositionSetpoint))
    assert sp.position == (1.0, 0.0, -2.0) and sp.yaw == 0.0
    assert all(np.isnan(sp.velocity)) and all(np.isnan(sp.acceleration))  # not set


def test_table_playback_records_what_was_sent():
    core = _core()
    core.on_command(0.0, cmds.Goto(position=[0.0, 0.0, -2.0]))
    U = np.column_stack([np.linspace(0, 1, 21), np.zeros(21)])
    core.on_command(0.0, cmds.Table(t_ilc=0.05, U=U.tolist(), start=0.5, iteration=3))
    _run(core, 0.0, 2.0)
    table_sent = [s for s in core.sent if s.j == 3 and s.k >= 0]
    assert len(table_sent) == pytest.approx(30, abs=1)  # from t = 0.5 s on
    for s in table_sent:
        assert s.position[0] == pytest.approx(U[s.k, 0])
    before = [s for s in core.sent if s.j == 3 and s.k < 0]
    assert all(np.allclose(s.position, core.target) for s in before)  # hold until start


def test_a_refused_command_is_counted_and_changes_nothing():
    core = _core()
    core.on_command(0.0, cmds.Goto(position=[1.0, 0.0, -2.0]))
    with pytest.raises(CommandError, match="controller 'pid'"):
        core.on_command(0.1, cmds.SelectController(name="pid"))
    assert core.rejected_commands == 1
    assert core.controller.name == "px4" and core.state == "goto"


def test_gcs_loss_holds_then_lands_and_recovers():
    core = _core()
    core.on_command(0.0, cmds.Goto(position=[1.0, 0.0, -2.0]))
    actions = _run(core, 0.0, 12.0, gcs=False)
    assert core.gcs_lost
    hold_t = next(t for t, a in actions if isinstance(a, act.PositionSetpoint) and
                  a.position[0] == pytest.approx(0.0))
    assert hold_t == pytest.approx(1.0, abs=0.06)  # gcs_timeout
    land_t = next(t for t, a in actions if isinstance(a, act.Land))
    assert land_t == pytest.approx(10.0, abs=0.02)  # gcs_land_timeout
    core.on_command(12.0, cmds.Heartbeat())
    assert not core.gcs_lost
    assert any("GCS back" in e for e in core.events)


FENCE = ((-6.0, 6.0), (-3.0, 3.0), (-4.0, 0.0))  # gcs/arenas/flyart.yaml


def _fenced():
    from fcc.core import Geofence

    core = FccCore(FccConfig("antx", "antx", fence=Geofence(*FENCE)))
    core.on_fcu(0.0, FcuDigest(armed=True, in_air=True, mode="OFFBOARD",
                               position=np.array([0.0, 0.0, -2.0])))
    return core


@pytest.mark.parametrize(("position", "message"), [
    ([30.0, 0.0, -2.0], r"\[30.0, 0.0, -2.0\] is outside the arena fence: north must be in "
                        r"\[-5.8, 5.8\] m \(volume \[-6, 6\] m less a 0.2 m braking margin\)"),
    ([0.0, 2.9, -2.0], r"east must be in \[-2.8, 2.8\]"),
    ([0.0, 0.0, 1.0], r"down must be in \[-3.8, -0.2\]"),  # into the floor
    ([0.0, 0.0, -3.9], r"down must be in \[-3.8, -0.2\]"),  # into the ceiling
])
def test_goto_outside_the_fence_is_refused_and_nothing_moves(position, message):
    core = _fenced()
    core.on_command(0.0, cmds.Goto(position=[1.0, 0.0, -2.0]))
    with pytest.raises(CommandError, match=r"command 'goto' refused: .*" + message):
        core.on_command(0.1, cmds.Goto(position=position))
    assert core.rejected_commands == 1 and core.target.tolist() == [1.0, 0.0, -2.0]
    sp = [a for _, a in _run(core, 0.1, 1.0) if isinstance(a, act.PositionSetpoint)]
    assert sp and all(a.position == (1.0, 0.0, -2.0) for a in sp)


def test_table_with_a_point_outside_the_fence_is_refused():
    core = _fenced()
    core.on_command(0.0, cmds.Goto(position=[0.0, 0.0, -2.0]))
    U = np.column_stack([np.linspace(0, 5.9, 21), np.zeros(21)])
    with pytest.raises(CommandError, match=r"point 20 \[5.9, 0.0, -2.0\] is outside the arena "
                                           r"fence: north must be in \[-5.8, 5.8\]"):
        core.on_command(0.0, cmds.Table(t_ilc=0.05, U=U.tolist(), start=0.5))
    with pytest.raises(CommandError, match=r"point 1 \[0.0, 0.0, -0.1\] .* down must be"):
        core.on_command(0.0, cmds.Table(t_ilc=0.05, U=[[0.0, 0.0, -2.0], [0.0, 0.0, -0.1]],
                                        start=0.5))
    assert core.table is None and core.state == "goto" and core.rejected_commands == 2
    core.on_command(0.0, cmds.Table(t_ilc=0.05, U=(U * 0.9).tolist(), start=0.5))
    assert core.state == "table"  # inside: flown


def test_takeoff_above_the_fence_is_refused_and_no_fence_means_no_check():
    core = _fenced()
    with pytest.raises(CommandError, match=r"take-off to 3.9 m is above the arena fence"):
        core.on_command(0.0, cmds.Takeoff(altitude=3.9))
    core.on_command(0.0, cmds.Takeoff(altitude=2.0))
    free = _core()
    free.on_command(0.0, cmds.Goto(position=[30.0, 0.0, -2.0]))  # no fence configured
    assert free.target.tolist() == [30.0, 0.0, -2.0]


def test_status_carries_the_drop_counts():
    from learnfly.intake import Drops

    drops = Drops()
    core = FccCore(FccConfig("antx", "antx"), drops=drops)
    drops.drop("learnfly/mocap/antx/pose", "future", "a frame from the future", None)
    assert core.status()["dropped"] == {"learnfly/mocap/antx/pose": {"future": 1}}


def test_fence_from_the_arena_file_matches_the_gcs_arena():
    from pathlib import Path

    from fcc.core import Geofence
    from gcs.arena import load_arena

    arena = load_arena("flyart")
    fence = Geofence.from_arena_file(arena.source)
    assert (fence.north, fence.east, fence.down) == (arena.north, arena.east, arena.down)
    assert FENCE == (fence.north, fence.east, fence.down)
    assert Path(arena.source).name == "flyart.yaml"

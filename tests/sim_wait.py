"""Waiting on an arena link in *sim* time (never a wall-clock sleep that decides a result)."""

from __future__ import annotations


def until(link, predicate, timeout: float, step: float = 0.1) -> bool:
    """Advance ``link`` until ``predicate()`` holds, for at most ``timeout`` sim seconds."""
    end = link.now() + timeout
    while link.now() < end:
        if predicate():
            return True
        link.advance(step)
    return predicate()



def take_off_inprocess(a, altitude: float = 2.0) -> None:
    """Arm an :class:`gcs.inprocess.InProcessArena` and take off as the GCS does: it is in
    AUTO_TAKEOFF 0.1 s later and in AUTO_LOITER within 20 s of sim time (both asserted)."""
    from learnfly import commands as cmds
    from learnfly.px4 import NavState

    a.command(cmds.Arm())
    a.command(cmds.Takeoff(altitude=altitude))
    a.run(0.1)
    assert a.sim.nav_state == NavState.AUTO_TAKEOFF
    assert a.run_until(lambda s: s.sim.nav_state == NavState.AUTO_LOITER, 20.0)

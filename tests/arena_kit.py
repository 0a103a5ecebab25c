"""What the free-running arena tests share: three real processes on probed ports
(:class:`gcs.launcher.Launcher`), a real Zenoh GCS node, the take-off to a hover in OFFBOARD
judged in sim time; and the process checks of the kill tests."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from gcs.arena import load_arena
from gcs.launcher import Launcher
from gcs.process import GcsNode, ZenohLink
from learnfly import commands as cmds
from tests.sim_wait import until


@contextmanager
def hovering(tmp_path: Path, ports, position, speed: float, settle: float = 8.0,
             secret=None, flightlog=None) -> Iterator[tuple[GcsNode, ZenohLink, Launcher]]:
    """Spawn the arena free-running at ``speed`` on ``ports`` (``secret``: an arena secret
    for every process), take off to 2 m and go to ``position`` in OFFBOARD (asserted after
    ``settle`` s of sim time); yields (node, link, launcher) and stops everything after."""
    launcher = Launcher(tmp_path, "antx", speed=speed,
                        secret=None if secret is None else secret.path, **ports.launcher_kw())
    node = GcsNode(load_arena("flyart"), "antx", speed=speed, flightlog=flightlog,
                   connect=[ports.endpoint], secret=None if secret is None else secret.path)
    try:
        launcher.start()
        node.start()
        for _ in range(60):
            if node.wait_for_vehicle(1.0):
                break
            launcher.check()  # a child that died says why
        assert node.wait_for_vehicle(1.0), "no truth / FCC status from the processes"
        link = ZenohLink(node)
        link.advance(1.0)
        _take_off_to(link, position, settle)
        yield node, link, launcher
    finally:
        node.close()
        launcher.stop()


@contextmanager
def hovering_lockstep(tmp_path: Path, ports, position, settle: float = 8.0,
                      arena=None, flightlog=None) -> Iterator:
    """As :func:`hovering`, in lockstep (``gcs.links.open_link``: an authenticated arena,
    its secret in the run directory): yields the :class:`gcs.lockstep_link.LockstepLink`
    (``.node``, ``.launcher``), hovering at ``position`` in OFFBOARD."""
    from gcs.links import LinkOptions, open_link

    opts = LinkOptions(kind="spawn", lockstep=True, zenoh_port=ports.zenoh,
                       api_port=ports.api, fcu_extra=tuple(ports.fcu_args(api=False)))
    with open_link("antx", None, arena or load_arena("flyart"), 0, opts, flightlog,
                   tmp_path / "run", progress=lambda s: None) as link:
        _take_off_to(link, position, settle)
        yield link


def _take_off_to(link, position, settle: float) -> None:
    link.command(cmds.Arm())
    assert until(link, link.armed, 10.0)
    link.command(cmds.Takeoff(altitude=2.0))
    # the FCC reports PX4 nav-state names (learnfly.px4.NavState), no remapping
    assert until(link, lambda: link.flying() and link.mode() == "AUTO_LOITER", 20.0)
    link.command(cmds.Goto(position=[float(x) for x in position], yaw=0.0))
    link.advance(settle)
    assert link.mode() == "OFFBOARD"


def gcs_still_flies(link, target, seconds: float = 6.0, tolerance: float = 0.10) -> float:
    """After an attack: the GCS's own ``goto target`` is flown (the worst distance from
    ``target`` over the last second of ``seconds``, below ``tolerance``), then it lands."""
    link.command(cmds.Goto(position=[float(x) for x in target], yaw=0.0))
    link.advance(seconds)
    _, p = link.frames_since(link.now() - 1.0)
    err = float(np.max(np.linalg.norm(p - np.asarray(target, dtype=float), axis=1)))
    print(f"the GCS's goto {list(target)}: within {100 * err:.1f} cm after {seconds:g} s")
    assert err < tolerance
    link.command(cmds.Land())
    assert until(link, lambda: not link.flying(), 20.0)
    return err


def alive(pid: int) -> bool:
    """``pid`` runs (a zombie of ours, reaped by nobody until the test ends, is dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False

"""A mocap dropout through the three real processes (``gcs mocap``, ``fcu-sim``, ``fcc``) in
lockstep, with a real Zenoh GCS: the arena file occludes the vehicle for 0.5 s mid-hover.

The FCC's clock runs on through the dropout (in lockstep it is the arena's clock; free-running
it is fed by the FCU's own MAVLink stamps as well as the mocap capture times, see
``fcc/process.py``), so its set-point stream (judged by the messages' sim time ``t``) has no
gap beyond 2 t_ILC = 0.1 s, its status keeps coming, and the vehicle keeps hovering in
OFFBOARD on the FCU's inertial coasting. A mocap-only clock stopped the stream for the
dropout (~0.4 s gap). Lockstep makes the verdict independent of the host's load: the same
run gives the same numbers with CPU hogs beside it (issue 14, item 6).
"""

import numpy as np
import pytest
import yaml

from gcs.arena import ARENA_DIR, load_arena
from gcs.links import LinkOptions, open_link
from learnfly import commands as cmds
from tests.sim_wait import until

T_DROP, DROP = 20.0, 0.5  # s of sim time: the occlusion in the arena file
T_ILC = 0.05
HOVER = [0.0, 0.0, -2.0]
STATUS_PERIOD = 0.048  # the lockstep FCC's status period (learnfly.lockstep.STATUS_TICKS)


def _arena_file(tmp_path):
    doc = yaml.safe_load((ARENA_DIR / "flyart.yaml").read_text())
    doc["mocap"]["occlusions"] = [{"body": "antx", "start": T_DROP, "duration": DROP}]
    path = tmp_path / "flyart_dropout.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _fly_through_dropout(tmp_path, ports) -> tuple[list, list, list]:
    """Hover at HOVER in OFFBOARD through the dropout: (set-point times, status history
    (t, mode, in_air), mocap frames) over the run."""
    arena = load_arena(str(_arena_file(tmp_path)))
    opts = LinkOptions(kind="spawn", lockstep=True, zenoh_port=ports.zenoh,
                       api_port=ports.api, fcu_extra=tuple(ports.fcu_args(api=False)))
    status: list[tuple[float, str, bool]] = []
    with open_link("antx", None, arena, 0, opts, None, tmp_path / "run",
                   progress=lambda s: None) as link:
        node = link.node
        link.command(cmds.Arm())
        assert until(link, link.armed, 10.0)
        link.command(cmds.Takeoff(altitude=2.0))
        # the FCC reports PX4 nav-state names (learnfly.px4.NavState), no remapping
        assert until(link, lambda: link.flying() and link.mode() == "AUTO_LOITER", 20.0)
        link.command(cmds.Goto(position=HOVER, yaw=0.0))
        assert until(link, lambda: link.mode() == "OFFBOARD", 5.0)
        assert link.now() < T_DROP - 2.0, f"took off too late (t = {link.now():.1f} s)"
        while link.now() < T_DROP + DROP + 2.0:
            link.advance(0.02)
            s = node.status
            if s and (not status or float(s["t"]) > status[-1][0]):
                status.append((float(s["t"]), s["fcu_mode"], bool(s["in_air"])))
        return list(node.setpoint_times), status, list(node.frames)


@pytest.mark.timeout(240)
def test_setpoints_stream_through_a_mocap_dropout(tmp_path, arena_ports):
    sp_t, status, frames = _fly_through_dropout(tmp_path, arena_ports)
    lo, hi = T_DROP - 1.0, T_DROP + DROP + 1.5
    t = np.array(sorted(x for x in sp_t if lo <= x <= hi))
    st = [s for s in status if lo <= s[0] <= hi]
    frames = [f for f in frames if lo <= f.capture_time <= hi]
    in_drop = [f for f in frames if T_DROP <= f.capture_time < T_DROP + DROP]
    after = np.array([f.position for f in frames if f.capture_time > T_DROP + DROP + 0.5])
    worst = float(np.max(np.linalg.norm(after - HOVER, axis=1)))
    gap = float(np.max(np.diff(t)))
    st_gap = float(np.max(np.diff([s[0] for s in st])))
    print(f"dropout at {T_DROP:g} s for {DROP:g} s: {len(t)} set-points in [{lo:g}, {hi:g}] "
          f"s, largest gap {1000 * gap:.0f} ms (status: {1000 * st_gap:.0f} ms); "
          f"{len(in_drop)} mocap frames in the dropout; modes {sorted({s[1] for s in st})}; "
          f"worst hover error after it {100 * worst:.1f} cm")
    assert not in_drop and len(frames) > 100  # the arena file's occlusion happened
    assert t[0] - lo < 0.1 and hi - t[-1] < 0.1
    assert gap <= 2 * T_ILC + 1e-9  # no hole in the stream (the mocap-only clock left 435 ms)
    assert st_gap <= 2 * STATUS_PERIOD + 1e-9  # the status (the GCS watchdog) on that clock
    assert st and all(mode == "OFFBOARD" and in_air for _, mode, in_air in st)
    assert worst < 0.15  # still hovering

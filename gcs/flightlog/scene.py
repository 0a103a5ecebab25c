"""3D scene entities of the run log (``foxglove.SceneUpdate``), for Foxglove's 3D panel.

``/scene/arena`` (once): the arena's flight volume as a wire box. ``/scene/paths`` (at the
end of every trial): the reference ``Y_d`` and the measured ``Y_j`` of trial ``j`` as line
strips at the flight altitude, one entity per trial (``trial_<j>``, coloured from blue at
j = 0 to green at the last) plus ``reference`` (white). All in frame ``ned``; the entities
never expire, so the panel shows the learning converge trial by trial.
"""

from __future__ import annotations

from collections.abc import Sequence

from foxglove import messages as fm

from gcs.flightlog.encode import stamp

ARENA_TOPIC = "/scene/arena"
PATHS_TOPIC = "/scene/paths"
_EDGES = [(0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4),
          (0, 4), (1, 5), (2, 6), (3, 7)]


def _color(r: float, g: float, b: float, a: float = 1.0) -> fm.Color:
    return fm.Color(r=r, g=g, b=b, a=a)


def _pt(n: float, e: float, d: float) -> fm.Point3:
    return fm.Point3(x=float(n), y=float(e), z=float(d))


def arena_update(t_ns: int, name: str, north: Sequence[float], east: Sequence[float],
                 down: Sequence[float]) -> fm.SceneUpdate:
    """The flight volume ``north x east x down`` (m NED) as 12 grey edges."""
    corners = [_pt(n, e, d) for n in north for e in east for d in down]
    pts = [corners[i] for a, b in _EDGES for i in (a, b)]
    box = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, thickness=0.02,
                           points=pts, color=_color(0.6, 0.6, 0.6, 0.8))
    floor = fm.TextPrimitive(pose=fm.Pose(position=fm.Vector3(x=float(north[0]),
                                                               y=float(east[0]),
                                                               z=float(down[1]))),
                             billboard=True, font_size=14.0, scale_invariant=True,
                             color=_color(0.8, 0.8, 0.8), text=f"arena {name}")
    return fm.SceneUpdate(entities=[fm.SceneEntity(
        timestamp=stamp(t_ns), frame_id="ned", id="arena", lines=[box], texts=[floor])])


def _strip(table: Sequence[Sequence[float]], down: float, color: fm.Color,
           thickness: float) -> fm.LinePrimitive:
    return fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=thickness,
                            points=[_pt(n, e, down) for n, e in table], color=color)


def trial_color(j: int, n_trials: int | None) -> fm.Color:
    """Blue at j = 0 to green at the last trial (or after 10 when the count is unknown)."""
    last = max((n_trials or 11) - 1, 1)
    f = min(j / last, 1.0)
    return _color(0.1, 0.3 + 0.6 * f, 1.0 - 0.8 * f)


def paths_update(t_ns: int, j: int, Y_d: Sequence[Sequence[float]],
                 Y_j: Sequence[Sequence[float]], down: float, tag: str = "",
                 n_trials: int | None = None) -> fm.SceneUpdate:
    """``reference`` and ``trial_<j>`` (``tag`` prefixes both ids, e.g. a transfer case)."""
    pre = f"{tag}/" if tag else ""
    ts = stamp(t_ns)
    ref = fm.SceneEntity(timestamp=ts, frame_id="ned", id=f"{pre}reference",
                         lines=[_strip(Y_d, down, _color(1.0, 1.0, 1.0, 0.9), 0.015)])
    flown = fm.SceneEntity(timestamp=ts, frame_id="ned", id=f"{pre}trial_{j}",
                           lines=[_strip(Y_j, down, trial_color(j, n_trials), 0.02)],
                           metadata=[fm.KeyValuePair(key="j", value=str(j))])
    return fm.SceneUpdate(entities=[ref, flown])


__all__ = ["ARENA_TOPIC", "PATHS_TOPIC", "arena_update", "paths_update", "trial_color"]

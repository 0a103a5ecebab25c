"""An uploaded geofence (MAVLink mission type 1) as PX4's navigator ``Geofence`` (pure).

Zones are polygons and circles in the local NE plane, each an inclusion or an exclusion.
As PX4 (``Geofence::checkPolygons``) a position is inside when it is inside at least one
inclusion zone (if there are any) and outside every exclusion zone; the zones are
horizontal (PX4 ignores a polygon's altitude). :class:`ZoneFence` also keeps the arena box
(:class:`fcu_sim.geofence.Geofence`, if the vehicle has one) and is inside only where both
are, so an upload can narrow the flight volume but never widen the arena. It offers what
the commander and the failsafe use of a fence: :meth:`contains`, :meth:`clip` (the nearest
point inside, for a hold) and :meth:`predicted` (``GF_PREDICT``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fcu_sim.geofence import CLIP_INSET, Geofence

MARCH_STEP, MARCH_STEPS = 0.01, 50  # m, count: the search inwards from a vertex


@dataclass(frozen=True)
class Zone:
    """One zone: a polygon (``vertices``, (n, 2) NE metres, n >= 3) or a circle
    (``center`` NE metres and ``radius`` m > 0)."""

    inclusion: bool
    vertices: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0

    def __post_init__(self):
        if self.vertices and len(self.vertices) < 3:
            raise ValueError(f"fence polygon has {len(self.vertices)} vertices, needs >= 3")
        if not self.vertices and not self.radius > 0:
            raise ValueError(f"fence circle radius = {self.radius} m, must be > 0")

    def inside(self, ne: np.ndarray) -> bool:
        """Whether the NE point is inside the zone (even-odd rule for polygons)."""
        if not self.vertices:
            return bool(np.hypot(*(ne - np.asarray(self.center))) <= self.radius)
        v = np.asarray(self.vertices)
        x, y = float(ne[0]), float(ne[1])
        inside = False
        for k in range(len(v)):
            (x1, y1), (x2, y2) = v[k], v[k - 1]
            if (y1 > y) != (y2 > y) and x < (x2 - x1) * (y - y1) / (y2 - y1) + x1:
                inside = not inside
        return inside

    def boundary_points(self, ne: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The nearest boundary point to ``ne`` on each edge (or the circle), with the
        edge's unit normal: [(point, normal), ...]."""
        if not self.vertices:
            c = np.asarray(self.center)
            d = ne - c
            n = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else np.array([1.0, 0.0])
            return [(c + n * self.radius, n)]
        v = np.asarray(self.vertices, dtype=float)
        out = []
        for k in range(len(v)):
            a, b = v[k - 1], v[k]
            ab = b - a
            s = float(np.clip(np.dot(ne - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
            normal = np.array([-ab[1], ab[0]]) / max(float(np.linalg.norm(ab)), 1e-12)
            out.append((a + s * ab, normal))
        return out

    def boundary_samples(self, step: float = 0.05) -> list[tuple[np.ndarray, np.ndarray]]:
        """Points every ``step`` metres along the boundary, with their unit normals (the
        clip's candidates where zones meet and the nearest boundary point will not do)."""
        out = []
        if not self.vertices:
            c = np.asarray(self.center)
            n = max(8, int(2 * np.pi * self.radius / step))
            for a in np.linspace(0, 2 * np.pi, n, endpoint=False):
                u = np.array([np.cos(a), np.sin(a)])
                out.append((c + self.radius * u, u))
            return out
        v = np.asarray(self.vertices, dtype=float)
        for k in range(len(v)):
            a, b = v[k - 1], v[k]
            ab = b - a
            length = max(float(np.linalg.norm(ab)), 1e-12)
            normal = np.array([-ab[1], ab[0]]) / length
            for s in np.linspace(0, 1, max(2, int(length / step)) + 1):
                out.append((a + s * ab, normal))
        return out

    def distance_outside(self, ne: np.ndarray) -> float:
        """How far a point that breaks this zone's rule is from its boundary (0 if none)."""
        if self.inside(ne) == self.inclusion:
            return 0.0
        return min(float(np.linalg.norm(p - ne)) for p, _ in self.boundary_points(ne))


@dataclass(frozen=True)
class ZoneFence:
    """The arena box (``base``, None: none) and the uploaded zones."""

    zones: tuple[Zone, ...]
    base: Geofence | None = None

    def zones_contain(self, position_ned) -> bool:
        """PX4's rule: inside an inclusion zone (if any) and outside every exclusion."""
        ne = np.asarray(position_ned, dtype=float)[:2]
        inclusions = [z for z in self.zones if z.inclusion]
        if inclusions and not any(z.inside(ne) for z in inclusions):
            return False
        return not any(z.inside(ne) for z in self.zones if not z.inclusion)

    def contains(self, position_ned) -> bool:
        """Inside the arena box (if any) and the zones."""
        p = np.asarray(position_ned, dtype=float)
        if not np.all(np.isfinite(p)):
            return False
        return (self.base is None or self.base.contains(p)) and self.zones_contain(p)

    def excursion(self, position_ned) -> float:
        """How far a position is outside the zones, m (0 inside); the arena box aside."""
        ne = np.asarray(position_ned, dtype=float)[:2]
        inclusions = [z for z in self.zones if z.inclusion]
        worst = 0.0
        if inclusions and not any(z.inside(ne) for z in inclusions):
            worst = min(z.distance_outside(ne) for z in inclusions)
        for z in self.zones:
            if not z.inclusion:
                worst = max(worst, z.distance_outside(ne))
        return worst

    def clip(self, position_ned, inset: float = CLIP_INSET) -> np.ndarray:
        """The nearest point ``inset`` metres inside the fence (a hold or a target)."""
        p = np.asarray(position_ned, dtype=float)
        q = p if self.base is None else self.base.clip(p, inset)
        if self._deep_inside(q, inset):
            return q
        best, best_d = q, np.inf
        for z in self.zones:
            for b, normal in z.boundary_points(q[:2]) + z.boundary_samples():
                for sign in (1.0, -1.0):
                    c = q.copy()
                    c[:2] = b + sign * inset * normal
                    if self.base is not None:
                        c = self.base.clip(c, inset)
                    d = float(np.linalg.norm(c - p))
                    if d < best_d and self._deep_inside(c, 0.5 * inset):
                        best, best_d = c, d
        for z in self.zones:  # near a vertex: from each vertex a little towards the centre
            if not (z.inclusion and z.vertices):
                continue
            v = np.asarray(z.vertices, dtype=float)
            centre = v.mean(axis=0)
            for vert in v:
                u = (centre - vert) / max(float(np.linalg.norm(centre - vert)), 1e-9)
                for k in range(1, MARCH_STEPS + 1):
                    c = q.copy()
                    c[:2] = vert + u * k * MARCH_STEP
                    if self._deep_inside(c, 0.5 * inset):
                        d = float(np.linalg.norm(c - p))
                        if d < best_d:
                            best, best_d = c, d
                        break
        return best

    def _deep_inside(self, p: np.ndarray, inset: float) -> bool:
        """Inside, and no zone boundary within ``inset`` that the point is on the wrong
        side of soon (a clipped hold must not sit on the line)."""
        if not self.contains(p):
            return False
        ne = p[:2]
        for z in self.zones:
            near = min(float(np.linalg.norm(b - ne)) for b, _ in z.boundary_points(ne))
            if near < inset - 1e-9:
                return False
        return True

    predicted = staticmethod(Geofence.predicted)


"""Mission files (``missions/*.yaml``): validated at load, errors name file, field and rule.

See ``missions/README.md`` for every field. A mission describes one learning run: the
vehicle and arena, the reference trajectory, the controller, the learning algorithm and
its parameters, the settle rule before each trial (Remark 54), safety limits and logging.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gcs.arena import Arena, load_arena
from gcs.learning.factory import ALGORITHMS
from learnfly.config import ConfigError, Section, load_yaml
from learnfly.trajectory import EightShape
from learnfly.vehicle import available_vehicles

CONTROLLERS = ("px4", "mrac", "mrac-hedging", "l1")
MODEL_SOURCES = ("thesis", "identified")
BETWEEN = ("hover", "land")


@dataclass(frozen=True)
class Trajectory:
    """The reference: an eight-shape (eq. 9.13) or a table read from CSV (t, north, east)."""

    kind: str
    eight: EightShape | None = None
    table_t: np.ndarray | None = None
    table_p: np.ndarray | None = None  # (n, 2) north, east
    altitude: float = 2.0

    @property
    def duration(self) -> float:
        return self.eight.duration if self.eight else float(self.table_t[-1])

    def position(self, t: np.ndarray) -> np.ndarray:
        """NED positions at ``t`` (s from the trajectory start), holding the ends."""
        if self.eight:
            return self.eight.position(t)
        t = np.clip(np.atleast_1d(np.asarray(t, float)), self.table_t[0], self.table_t[-1])
        out = np.empty((t.size, 3))
        out[:, 0] = np.interp(t, self.table_t, self.table_p[:, 0])
        out[:, 1] = np.interp(t, self.table_t, self.table_p[:, 1])
        out[:, 2] = -self.altitude
        return out

    @property
    def start(self) -> np.ndarray:
        return self.position(np.array([0.0]))[0]


@dataclass(frozen=True)
class Learning:
    algorithm: str
    iterations: int
    t_ilc: float
    W_e: float
    W_du: float
    W_u: float
    P0: float
    R: float
    Q: float
    accel_max: float | None  # m/s², bound on the set-point acceleration (eqs. 9.7-9.9)
    model: str  # thesis | identified


@dataclass(frozen=True)
class Mission:
    name: str
    source: str
    vehicle: str
    profile: str | None
    arena: Arena
    trajectory: Trajectory
    controller: str
    learning: Learning
    settle_tolerance: float
    settle_hold: float
    settle_timeout: float
    between: str
    speed_limit: float
    margin: float
    takeoff_altitude: float
    log_dir: str
    seed: int


def _trajectory(s: Section, base: Path) -> Trajectory:
    kind = s.text("type", choices=("eight", "table"))
    altitude = s.number("altitude", 2.0, min=0.5, max=3.9)
    if kind == "eight":
        laps = s.integer("laps", 1, min=1, max=20)
        ramp = s.number("ramp", 2.0, min=0.5, max=10.0)
        scale = s.number("time_scale", 1.0, min=0.5, max=10.0)
        center = s.vector("center", 2, (0.0, 0.0))
        s.finish()
        if ramp > 4.0 * laps:
            raise s.error("ramp", f"= {ramp:g}, must be at most 4 s per lap ({4 * laps} s)")
        return Trajectory("eight", EightShape(laps, ramp, scale, altitude, center),
                          altitude=altitude)
    name = s.text("file")
    s.finish()
    path = (base / name) if not Path(name).is_absolute() else Path(name)
    if not path.is_file():
        raise s.error("file", f"= {name!r}: file not found ({path})")
    rows = []
    with open(path, newline="") as f:
        for i, row in enumerate(csv.reader(f)):
            if not row or row[0].strip().startswith("#") or (i == 0 and not _is_number(row[0])):
                continue
            try:
                rows.append([float(v) for v in row[:3]])
            except ValueError as exc:
                raise s.error("file", f"{path}: line {i + 1} is not 't, north, east' numbers"
                              ) from exc
    data = np.array(rows)
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != 3 or \
            not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
        raise s.error("file", f"{path}: needs >= 2 rows 't, north, east' with increasing t")
    return Trajectory("table", None, data[:, 0] - data[0, 0], data[:, 1:3], altitude)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def parse_learning(ls: Section, iterations: int | None = None, algorithm: str | None = None,
                   model_sources: tuple[str, ...] = MODEL_SOURCES,
                   algorithms: tuple[str, ...] = ALGORITHMS) -> Learning:
    """The ``learning`` section (also used by the transfer mission's source and target).

    ``iterations`` given: the section has no ``iterations`` field (the caller knows it);
    ``algorithm`` given: its default.
    """
    algorithm = ls.text("algorithm", algorithm if algorithm else ..., choices=algorithms)
    if iterations is None:
        iterations = ls.integer("iterations", 3, min=0, max=100)
    t_ilc = ls.number("t_ilc", 0.05, min=0.005, max=0.5)
    w = ls.section("weights", {})
    W_e, W_du, W_u = (w.number("W_e", 1.0, min=0.0), w.number("W_du", 0.01, min=0.0),
                      w.number("W_u", 0.0, min=0.0))
    w.finish()
    sm = ls.section("smoother", {})
    P0 = sm.number("P0", 0.1, min=0.0, min_exclusive=True)
    R = sm.number("R", 0.01, min=0.0, min_exclusive=True)
    Q = sm.number("Q", 0.1, min=0.0, min_exclusive=True)
    sm.finish()
    cons = ls.section("constraints", {})
    accel_max = cons.number("accel_max", None, min=0.0, min_exclusive=True)
    cons.finish()
    md = ls.section("model", {"source": "thesis"})
    model = md.text("source", "thesis", choices=model_sources)
    md.finish()
    ls.finish()
    return Learning(algorithm, iterations, t_ilc, W_e, W_du, W_u, P0, R, Q, accel_max,
                    model)


class RunFields(NamedTuple):
    """The fields every mission file shares: settle, safety, logging and seed."""

    settle_tolerance: float
    settle_hold: float
    settle_timeout: float
    speed_limit: float
    margin: float
    takeoff_altitude: float
    log_dir: str
    seed: int


def parse_run_fields(s: Section, altitude: float) -> RunFields:
    """``settle``, ``safety``, ``logging`` and ``seed`` of a mission or transfer mission."""
    st = s.section("settle", {})
    settle = (st.number("tolerance", 0.05, min=0.005, max=1.0),
              st.number("hold", 1.0, min=0.0, max=30.0),
              st.number("timeout", 30.0, min=1.0, max=600.0))
    st.finish()
    sf = s.section("safety", {})
    safety = (sf.number("speed_limit", 3.0, min=0.1, max=10.0),
              sf.number("margin", 0.3, min=0.0, max=2.0),
              sf.number("takeoff_altitude", altitude, min=0.5, max=3.9))
    sf.finish()
    lg = s.section("logging", {})
    log_dir = lg.text("dir", "runs")
    lg.finish()
    return RunFields(*settle, *safety, log_dir, s.integer("seed", 0, min=0))


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission file; raise :class:`ConfigError` naming the field."""
    path = Path(path)
    s = Section(load_yaml(path), str(path))
    name = s.text("mission", path.stem)
    vehicle = s.text("vehicle", choices=available_vehicles())
    profile = s.raw("profile", None)
    if profile is not None and not isinstance(profile, str):
        raise s.error("profile", f"= {profile!r}, must be a profile name")
    try:
        arena = load_arena(s.text("arena", "flyart"))
    except ConfigError as exc:
        raise s.error("arena", f"could not be loaded: {exc}") from exc
    trajectory = _trajectory(s.section("trajectory"), path.parent)
    controller = s.text("controller", "px4", choices=CONTROLLERS)
    learning = parse_learning(s.section("learning"))
    between = s.text("between_iterations", "hover", choices=BETWEEN)
    rf = parse_run_fields(s, trajectory.altitude)
    s.finish()
    mission = Mission(name, str(path), vehicle, profile, arena, trajectory, controller,
                      learning, rf.settle_tolerance, rf.settle_hold, rf.settle_timeout, between,
                      rf.speed_limit, rf.margin, rf.takeoff_altitude, rf.log_dir, rf.seed)
    _check_safety(mission, s)
    return mission


def _check_safety(m: Mission, s: Section) -> None:
    """The reference must stay in the arena (with margin) and under the speed limit."""
    dt = 0.01
    t = np.arange(0.0, m.trajectory.duration + dt, dt)
    p = m.trajectory.position(t)
    for k in (0, int(np.argmax(np.abs(p[:, 0]))), int(np.argmax(np.abs(p[:, 1])))):
        if not m.arena.contains(p[k], m.margin):
            raise ConfigError(
                s.source, "trajectory",
                f"leaves the arena {m.arena.name!r} (with margin {m.margin:g} m) at t = "
                f"{t[k]:.2f} s, NED {np.round(p[k], 2).tolist()}; allowed north "
                f"{list(m.arena.north)}, east {list(m.arena.east)}, down {list(m.arena.down)}")
    bad = np.flatnonzero([not m.arena.contains(q, m.margin) for q in p[:: max(1, len(p) // 400)]])
    if bad.size:
        raise ConfigError(s.source, "trajectory", f"leaves the arena {m.arena.name!r}")
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    if speed.max() > m.speed_limit:
        k = int(np.argmax(speed))
        raise ConfigError(
            s.source, "trajectory",
            f"reaches {speed.max():.2f} m/s at t = {t[k]:.2f} s, above safety.speed_limit = "
            f"{m.speed_limit:g} m/s (slow it down with trajectory.time_scale)")
    if not math.isfinite(m.trajectory.duration) or m.trajectory.duration <= 0:
        raise ConfigError(s.source, "trajectory", "has no duration")

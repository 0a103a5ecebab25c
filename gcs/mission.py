"""Mission files (``missions/*.yaml``): validated at load, errors name file, field and rule.

See ``missions/README.md`` for every field. A mission describes one learning run: the
vehicle and arena, the reference trajectory, the controller, the learning algorithm and
its parameters, the settle rule before each trial (Remark 54), safety limits and logging.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gcs.arena import Arena, available_arenas, load_arena
from gcs.learning.factory import algorithms as learner_names
from learnfly import plugins
from learnfly.commands import MAX_TABLE_ROWS
from learnfly.config import NAME_PATTERN, ConfigError, Section, load_yaml, raise_all, read_text
from learnfly.trajectory import EightShape
from learnfly.vehicle import available_vehicles, load_description

# the built-in controllers and the plug-ins installed at import (learnfly.plugins); a
# mission file is checked against the ones installed when it is loaded
CONTROLLERS = plugins.controller_names()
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
    start: tuple[float, float] = (0.0, 0.0)  # where the vehicle stands at t = 0 (N, E)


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
    data = read_table(path, name, s)
    return Trajectory("table", None, data[:, 0] - data[0, 0], data[:, 1:3], altitude)


def read_table(path: Path, name: str, s: Section) -> np.ndarray:
    """The ``(n, 3)`` rows ``t, north, east`` of a CSV table: text, at most 1 MiB and
    :data:`MAX_TABLE_ROWS` rows of exactly three finite numbers, a header line allowed,
    t increasing; :class:`ConfigError` on ``trajectory.file`` otherwise."""
    try:
        text = read_text(path, "file")
    except ConfigError as exc:
        raise s.error("file", f"= {name[:80]!r}: {str(exc).removeprefix(f'{path}: ')} ({path})"
                      ) from exc
    rows: list[list[float]] = []
    try:
        for i, row in enumerate(csv.reader(io.StringIO(text))):
            if not row or row[0].strip().startswith("#") or (i == 0 and not _is_number(row[0])):
                continue
            values = [float(v) for v in row] if len(row) == 3 else []
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise s.error("file", f"{path}: line {i + 1} = {','.join(row)[:60]!r} is not "
                                      "three finite numbers 't, north, east'")
            if len(rows) >= MAX_TABLE_ROWS:
                raise s.error("file", f"{path}: more than {MAX_TABLE_ROWS} rows")
            rows.append(values)
    except (csv.Error, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise s.error("file", f"{path}: line {i + 1} is not 't, north, east' numbers ({exc})"
                      ) from exc
    data = np.array(rows).reshape(-1, 3)
    if data.shape[0] < 2 or np.any(np.diff(data[:, 0]) <= 0):
        raise s.error("file", f"{path}: needs >= 2 rows 't, north, east' with increasing t")
    return data


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def parse_learning(ls: Section, iterations: int | None = None, algorithm: str | None = None,
                   model_sources: tuple[str, ...] = MODEL_SOURCES,
                   algorithms: tuple[str, ...] | None = None) -> Learning:
    """The ``learning`` section (also used by the transfer mission's source and target).

    ``iterations`` given: the section has no ``iterations`` field (the caller knows it);
    ``algorithm`` given: its default. ``algorithms``: the choices (default: every learner
    installed, :func:`gcs.learning.factory.algorithms`).
    """
    algorithm = ls.text("algorithm", algorithm if algorithm else ...,
                        choices=learner_names() if algorithms is None else algorithms)
    if iterations is None:
        iterations = ls.integer("iterations", 3, min=1, max=100)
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
    if not log_dir.strip():
        log_dir = lg._bad("dir", "is empty, must be a directory", "runs")
    lg.finish()
    return RunFields(*settle, *safety, log_dir, s.integer("seed", 0, min=0))


def safe_stem(path: Path) -> str:
    """The file's stem as a safe name (the default of ``mission``)."""
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", path.stem)[:64] or "mission"
    return stem if stem[0].isalnum() else f"m{stem[:63]}"


def load_profile(s: Section, vehicle: str | None) -> str | None:
    """``profile``: none, or a profile the vehicle file has."""
    profile = s.raw("profile", None)
    if profile is None:
        return None
    if not isinstance(profile, str) or not NAME_PATTERN.fullmatch(profile):
        raise s.error("profile", f"= {str(profile)[:80]!r}, must be a profile name")
    if vehicle is not None:
        try:
            load_description(vehicle, profile)
        except ConfigError as exc:
            raise s.error("profile", f"= {profile!r}: {exc}") from exc
    return profile


def check_sizes(source: str, trajectory: Trajectory, learning: Learning) -> None:
    """The set-point table and the lifted model fit (checked at load, not after take-off)."""
    n = int(round(trajectory.duration / learning.t_ilc)) + 1
    if n > MAX_TABLE_ROWS:
        raise ConfigError(source, "learning.t_ilc", f"= {learning.t_ilc:g} s gives a table of {n} "
                          f"rows for {trajectory.duration:.1f} s, more than {MAX_TABLE_ROWS}")
    need = lifted_bytes(n)
    if learning.algorithm != "none" and need > MAX_LIFTED_BYTES:
        raise ConfigError(
            source, "learning.t_ilc",
            f"= {learning.t_ilc:g} s over {trajectory.duration:.1f} s gives N = {n} samples: the "
            f"lifted model needs ~{need / 2**30:.1f} GiB, more than {MAX_LIFTED_BYTES / 2**30:g} "
            f"GiB (N <= {MAX_LIFTED_SAMPLES}); raise t_ilc or shorten the trajectory")


def lifted_bytes(n: int, n_axes: int = 2) -> int:
    """Memory of the lifted problem: about eight dense (n_axes N)² float64 matrices
    (F, the smoother's and Q-ILC's, eqs. 9.4-9.6)."""
    return 8 * (n_axes * n) ** 2 * 8


MAX_LIFTED_BYTES = 1 << 30
MAX_LIFTED_SAMPLES = 2896  # lifted_bytes(2896) <= 1 GiB


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission file; raise :class:`ConfigError` naming the field (every
    error of the file at once: :class:`learnfly.config.MultiConfigError`)."""
    path = Path(path)
    errors: list[ConfigError] = []
    s = Section(load_yaml(path), str(path), errors=errors)
    name = s.name("mission", safe_stem(path))
    vehicle = profile = arena = trajectory = learning = None
    with s.collect():
        vehicle = s.text("vehicle", choices=available_vehicles())
    with s.collect():
        profile = load_profile(s, vehicle)
    with s.collect():
        arena_name = s.text("arena", "flyart", choices=available_arenas())
        try:
            arena = load_arena(arena_name)
        except ConfigError as exc:
            raise s.error("arena", f"could not be loaded: {exc}") from exc
    with s.collect():
        trajectory = _trajectory(s.section("trajectory"), path.parent)
    controller = s.text("controller", "px4", choices=plugins.controller_names())
    with s.collect():
        learning = parse_learning(s.section("learning"))
    between = s.text("between_iterations", "hover", choices=BETWEEN)
    start = s.vector("start", 2, (0.0, 0.0))
    rf = parse_run_fields(s, trajectory.altitude if trajectory else 2.0)
    s.raw("sweep", None)  # gcs sweep's section, validated by gcs.sweep.parse_sweep
    s.finish()
    if trajectory is not None and learning is not None:
        with s.collect():
            check_sizes(s.source, trajectory, learning)
    raise_all(s.source, errors)
    mission = Mission(name, str(path), vehicle, profile, arena, trajectory, controller,
                      learning, rf.settle_tolerance, rf.settle_hold, rf.settle_timeout, between,
                      rf.speed_limit, rf.margin, rf.takeoff_altitude, rf.log_dir, rf.seed,
                      (float(start[0]), float(start[1])))
    if arena is not None and not arena.contains((*start, -1.0), rf.margin):
        raise ConfigError(s.source, "start", f"= {list(start)} is outside the arena "
                          f"{arena.name!r} (north {list(arena.north)}, east {list(arena.east)}, "
                          f"margin {rf.margin:g} m)")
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

"""``gcs sweep MISSION.yaml``: Monte Carlo of whole learning missions, in-process.

Every run flies the mission (take-off, the learning trials, landing) in its own
:class:`gcs.inprocess.InProcessArena` on a perturbed vehicle: the body (mass, inertia,
motor constant k_f, drag c_drag; :meth:`fcu_sim.vehicle.Vehicle.perturbed`), a steady
horizontal wind and the mocap noise are drawn from the ranges of the mission's ``sweep:``
section, while the FCC, the PX4 parameters and the learning model stay the nominal ones.
It is the nonlinear, full-stack counterpart of the Monte Carlo of Tables 9.2 / 10.2.

Runs are independent map items on :func:`learnfly.parallel.run_map` (local processes or
a Dask cluster, ``--scheduler``); each writes ``run_NNN/run.mcap`` and
``run_NNN/result.json``, which the progress line counts. :mod:`gcs.sweep_report` turns the
results into the summary. The draws of run i depend only on (``sweep.seed``, i).
``--batch`` flies the same runs on the batched tracking-only runner instead
(:mod:`gcs.sweep_batch`, :mod:`gcs.batch_runner`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from learnfly.config import ConfigError, Section, load_yaml

#: sweep.perturb keys: (allowed low, allowed high, unit / meaning)
PERTURBATIONS: dict[str, tuple[float, float, str]] = {
    "mass": (0.5, 2.0, "factor on physics.mass"),
    "inertia": (0.5, 2.0, "factor on each principal inertia, drawn per axis"),
    "k_f": (0.7, 1.5, "factor on the motor thrust constant physics.k_f"),
    "c_drag": (0.0, 5.0, "factor on the body drag physics.c_drag"),
    "wind": (0.0, 3.0, "steady horizontal wind speed [m/s], direction uniform"),
    "mocap_noise": (0.0, 0.01, "mocap position noise std [m] (arena mocap.position_std)"),
}


@dataclass(frozen=True)
class SweepConfig:
    """The ``sweep:`` section of a mission file."""

    runs: int
    trials: int  # learning trials per run (default: the mission's learning.iterations)
    seed: int  # master seed of the draws; run i flies with sim seed ``seed + i``
    converged_below: float  # m: a run has converged if its last e_pos is below this
    truth_hz: float  # in-process truth logging rate of each MCAP
    perturb: dict[str, tuple[float, float]]  # key of PERTURBATIONS -> (low, high)


def parse_sweep(s: Section, iterations: int) -> SweepConfig:
    """Validate a ``sweep:`` section (every range inside :data:`PERTURBATIONS`)."""
    runs = s.integer("runs", 32, min=1, max=10_000)
    trials = s.integer("trials", iterations, min=1, max=50)
    seed = s.integer("seed", 0, min=0, max=2**32 - 1)
    conv = s.number("converged_below", 0.05, min=0.0, max=10.0, min_exclusive=True)
    truth_hz = s.number("truth_hz", 50.0, min=1.0, max=1000.0)
    ps = s.section("perturb", {})
    perturb: dict[str, tuple[float, float]] = {}
    for key in list(ps.data):
        if key not in PERTURBATIONS:
            ps.raw(key)
            raise ps.error(key, f"is not a perturbation (known: {', '.join(PERTURBATIONS)})")
        lo_ok, hi_ok, what = PERTURBATIONS[key]
        lo, hi = ps.vector(key, 2)
        if not lo_ok <= lo <= hi <= hi_ok:
            raise ps.error(key, f"= [{lo:g}, {hi:g}], must be [low, high] with {lo_ok:g} <= "
                                f"low <= high <= {hi_ok:g} ({what})")
        perturb[key] = (lo, hi)
    ps.finish()
    s.finish()
    return SweepConfig(runs, trials, seed, conv, truth_hz, perturb)


def load_sweep(path: str | Path) -> tuple[Any, SweepConfig]:
    """The mission (:func:`gcs.mission.load_mission`) and its ``sweep:`` section."""
    from gcs.mission import load_mission

    mission = load_mission(path)
    data = load_yaml(path)
    if "sweep" not in data:
        raise ConfigError(str(path), "sweep", "is missing: gcs sweep needs a sweep: section "
                                              "(see missions/sweep_antx.yaml)")
    if not isinstance(data["sweep"], dict):
        raise ConfigError(str(path), "sweep", f"must be a mapping, got {str(data['sweep'])[:80]}")
    cfg = parse_sweep(Section(data["sweep"], str(path), "sweep"), mission.learning.iterations)
    return mission, cfg


@dataclass(frozen=True)
class RunSpec:
    """One map item: everything a worker needs (picklable, no open resources)."""

    index: int
    mission_file: str
    run_dir: str
    seed: int
    trials: int
    truth_hz: float
    body: dict[str, Any]  # Vehicle.perturbed factors
    wind: tuple[float, float]  # NED north, east [m/s]
    mocap_noise: float | None  # m, None: the arena's


def draw(cfg: SweepConfig, i: int) -> dict[str, Any]:
    """The perturbation of run ``i`` (uniform on each range; fixed draw order)."""
    import numpy as np  # lazy: `gcs --help` and `gcs fly` do not pay for it

    rng = np.random.default_rng([cfg.seed, i])
    out: dict[str, Any] = {}
    for key in PERTURBATIONS:  # always draw, so one range does not shift the others
        lo, hi = cfg.perturb.get(key, (math.nan, math.nan))
        u = rng.uniform(0.0, 1.0, 3 if key == "inertia" else 1)
        ang = rng.uniform(0.0, 2 * math.pi) if key == "wind" else 0.0
        if key not in cfg.perturb:
            continue
        vals = lo + (hi - lo) * u
        out[key] = tuple(float(v) for v in vals) if key == "inertia" else float(vals[0])
        if key == "wind":
            out["wind_direction_deg"] = math.degrees(ang)
    return out


def specs(mission_file: str | Path, cfg: SweepConfig, sweep_dir: Path,
          mission_seed: int) -> list[RunSpec]:
    out = []
    for i in range(cfg.runs):
        p = draw(cfg, i)
        w, ang = p.get("wind", 0.0), math.radians(p.get("wind_direction_deg", 0.0))
        out.append(RunSpec(i, str(mission_file), str(sweep_dir / f"run_{i:03d}"),
                           mission_seed + i, cfg.trials, cfg.truth_hz,
                           {k: p[k] for k in ("mass", "inertia", "k_f", "c_drag") if k in p},
                           (w * math.cos(ang), w * math.sin(ang)), p.get("mocap_noise")))
    return out


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Fly one perturbed mission in-process; write its MCAP and ``result.json``."""
    import numpy as np

    from gcs.inprocess import InProcessArena
    from gcs.links import InProcessLink, LinkOptions
    from gcs.logwire import wire_inprocess
    from gcs.mission import load_mission
    from gcs.runner import MissionAbortedError, MissionRunner
    from gcs.session import Session

    w0 = time.perf_counter()
    m = load_mission(spec.mission_file)
    m = dataclasses.replace(m, seed=spec.seed, learning=dataclasses.replace(
        m.learning, iterations=spec.trials))
    if spec.mocap_noise is not None:
        m = dataclasses.replace(m, arena=dataclasses.replace(m.arena, mocap=dataclasses.replace(
            m.arena.mocap, position_std=spec.mocap_noise)))
    res: dict[str, Any] = {"index": spec.index, "seed": spec.seed, "body": spec.body,
                           "wind": list(spec.wind), "mocap_noise": spec.mocap_noise,
                           "e_pos": [], "status": "ok", "sim_seconds": 0.0}
    info = {"mission": m.name, "source": m.source, "seed": spec.seed, "speed": 1.0,
            "sweep_run": spec.index}
    with Session(m.name, m.log_dir, spec.run_dir, LinkOptions(), info,
                 progress=lambda _: None) as s:
        s.record_provenance(m.source, [(m.vehicle, m.profile)], seed=spec.seed,
                            sweep=res | {"e_pos": None, "status": None})
        world = InProcessArena(m.vehicle, m.arena, seed=spec.seed, profile=m.profile,
                               perturb=spec.body, start=m.start)
        world.sim.body.wind = np.array([spec.wind[0], spec.wind[1], 0.0])  # NED air, m/s
        wire_inprocess(world, s.flog, m.vehicle, spec.truth_hz)
        world.run(1.0)
        link = InProcessLink(world)
        runner = MissionRunner(m, link, progress=lambda _: None, flightlog=s.flog,
                               on_trial=lambda tr, _r: res["e_pos"].append(float(tr.e_pos)))
        try:
            runner.run()
        except MissionAbortedError as exc:  # also InvalidTrialError: the run is a result
            res["status"] = f"{type(exc).__name__}: {exc}"
        except (ArithmeticError, ValueError, RuntimeError) as exc:  # a diverged vehicle
            res["status"] = f"error: {type(exc).__name__}: {exc}"
        if res["status"] != "ok":
            s.flog.event(link.now(), f"sweep run stopped: {res['status']}", level="error")
        res["sim_seconds"] = float(world.sim.t)
    res["wall_seconds"] = time.perf_counter() - w0
    res["mcap"] = str(Path(spec.run_dir) / "run.mcap")
    (Path(spec.run_dir) / "result.json").write_text(json.dumps(res, indent=1))
    return res


def _progress(sweep_dir: Path, n: int, t0: float, stop: threading.Event,
              out=sys.stdout) -> None:
    """Print ``sweep: k/n runs done ...`` as the runs' result.json files appear."""
    last = -1
    while True:
        done = sorted(sweep_dir.glob("run_*/result.json"))
        if len(done) != last:
            last = len(done)
            el = time.monotonic() - t0
            eta = f", ~{el / last * (n - last):.0f} s left" if 0 < last < n else ""
            fails = sum(json.loads(p.read_text()).get("status") != "ok" for p in done)
            tty = getattr(out, "isatty", lambda: False)()
            out.write(f"{chr(13) if tty else ''}sweep: {last}/{n} runs done ({fails} stopped "
                      f"early), {el:.0f} s{eta}{'   ' if tty else chr(10)}")
            out.flush()
        if stop.is_set():
            if getattr(out, "isatty", lambda: False)():
                out.write("\n")
            return
        stop.wait(1.0)


def sweep_dir_for(base: str | Path, name: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    d = Path(base) / f"{name}-sweep-{stamp}"
    k = 1
    while d.exists():
        d = Path(base) / f"{name}-sweep-{stamp}-{k}"
        k += 1
    return d


def run_sweep(mission_file: str | Path, out: str | Path | None = None, *,
              workers: int | None = None, executor=None, runs: int | None = None,
              trials: int | None = None, progress: bool = True, batch: bool = False,
              batch_size: int | None = None) -> tuple[Path, dict]:
    """Fly the sweep; return the sweep directory and the summary (also written there).
    ``batch``: on the batched tracking-only runner (:mod:`gcs.sweep_batch`)."""
    from gcs.sweep_report import write_report
    from learnfly.parallel import run_map

    m, cfg = load_sweep(mission_file)
    cfg = dataclasses.replace(cfg, runs=runs or cfg.runs, trials=trials or cfg.trials)
    sweep_dir = Path(out) if out else sweep_dir_for(m.log_dir, m.name)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    items = specs(mission_file, cfg, sweep_dir, m.seed)
    t0, c0 = time.monotonic(), _cpu_seconds()
    stop = threading.Event()
    th = threading.Thread(target=_progress, args=(sweep_dir, len(items), t0, stop),
                          daemon=True) if progress and not batch else None
    if th:
        th.start()
    try:
        if batch:
            from gcs.sweep_batch import run_batches

            say = (lambda text: print(f"{text} ({time.monotonic() - t0:.0f} s)", flush=True)) \
                if progress else None
            results = run_batches(items, str(mission_file), cfg.trials, batch_size=batch_size,
                                  workers=workers, executor=executor, progress=say)
        else:
            results = run_map(run_one, items, workers=workers, executor=executor)
    finally:
        stop.set()
        if th:
            th.join()
    wall = time.monotonic() - t0
    summary = write_report(sweep_dir, m.name, cfg, results, wall,
                           cpu_seconds=_cpu_seconds() - c0, batch=batch)
    return sweep_dir, summary


def _cpu_seconds() -> float:
    """CPU seconds of this process and its finished children (the local worker pool; a
    Dask cluster's workers are not counted)."""
    import resource

    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


def add_arguments(p) -> None:
    """The ``gcs sweep`` options (:mod:`gcs.cli` adds the subcommand)."""
    from learnfly.parallel import add_executor_args

    p.add_argument("mission", help="mission file with a sweep: section, e.g. "
                                   "missions/sweep_antx.yaml")
    p.add_argument("--out", default=None,
                   help="sweep directory (default <logging.dir>/<mission>-sweep-<time>)")
    p.add_argument("--runs", type=int, default=None, help="override sweep.runs")
    p.add_argument("--trials", type=int, default=None, help="override sweep.trials")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.add_argument("--batch", action="store_true",
                   help="fly the runs on the batched tracking-only runner (gcs/batch_runner.py:"
                        " every vehicle starts hovering at the trajectory start; no take-off,"
                        " FCC, MAVLink or mocap transport): the same draws, ~20x less wall "
                        "for the flights; see docs/sweep.md")
    p.add_argument("--batch-size", type=int, default=None, metavar="N",
                   help="with --batch: vehicles per batch (default: all in one batch in this "
                        "process; several batches go to --workers / --scheduler)")
    add_executor_args(p)


def command(args) -> int:
    """``gcs sweep``: 0 done (whatever the runs gave), 2 refused."""
    from gcs.sweep_report import format_summary
    from learnfly.parallel import executor_from_args

    if args.batch_size is not None and not args.batch:
        print("gcs sweep: --batch-size needs --batch", file=sys.stderr)
        return 2
    for flag in ("runs", "trials", "workers", "batch_size"):
        v = getattr(args, flag)
        if v is not None and v < 1:
            print(f"gcs sweep: --{flag.replace('_', '-')} = {v}, must be >= 1",
                  file=sys.stderr)
            return 2
    try:
        m, cfg = load_sweep(args.mission)
    except ConfigError as exc:
        print(f"gcs sweep: mission refused: {exc}", file=sys.stderr)
        return 2
    n, t = args.runs or cfg.runs, args.trials or cfg.trials
    if args.batch and m.controller != "px4":
        print(f"gcs sweep: --batch flies controller: px4 only; {args.mission} sets controller: "
              f"{m.controller} (fly it without --batch)", file=sys.stderr)
        return 2
    print(f"gcs sweep: {m.name}: {n} perturbed vehicles x {t} trials "
          f"({', '.join(f'{k} {lo:g}..{hi:g}' for k, (lo, hi) in cfg.perturb.items())})")
    if args.batch:
        print("gcs sweep: --batch: the BATCHED TRACKING-ONLY runner (no take-off, FCC, MAVLink "
              "or mocap transport; docs/sweep.md)")
    with executor_from_args(args) as ex:
        d, s = run_sweep(args.mission, args.out, workers=args.workers, executor=ex,
                         runs=args.runs, trials=args.trials, progress=not args.no_progress,
                         batch=args.batch, batch_size=args.batch_size)
    print(format_summary(s))
    print(f"gcs sweep: report {d / 'report.md'}, plot {d / 'sweep.png'}, MCAPs {d}/run_*/")
    return 0


__all__ = ["PERTURBATIONS", "RunSpec", "SweepConfig", "draw", "load_sweep", "parse_sweep",
           "add_arguments", "command", "run_one", "run_sweep", "specs"]

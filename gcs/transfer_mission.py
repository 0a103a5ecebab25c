"""Transfer missions (thesis §10.4, Algorithm 4): learn on a *source* drone, transfer the learnt
set-points through an H-infinity map, fly the *target* drone with them.

A transfer mission file (``missions/transfer_antx_to_adam0.yaml``) has the shared parts of a
mission (arena, trajectory, learning, settle, safety, logging, seed; see
``missions/README.md``) and three sections of its own:

* ``source``: ``vehicle``, ``profile``, ``controller``, ``iterations`` (N_S, the most S-ILC
  trials), ``e_pos_target`` (stop once a trial is below it; thesis 5 cm), ``learnt``
  (``next``: u_1^L = U_{j+1}, the update after the last trial, Algorithm 4; ``flown``: the
  table of the last trial, the one that met the target).
* ``target``: ``vehicle``, ``profile``, ``controller``, ``iterations`` (N_T trials per case),
  ``cases`` (any of ``no_tl`` (U_1 = Y_d), ``nominal``, ``uncertain``).
* ``transfer``: ``structure`` (orders, eqs. 10.14-10.15: 3/3), ``weight`` (makeweight),
  ``uncertainty`` (relative box on the target model's numerator / non-leading denominator
  coefficients, samples, seed), ``hold`` (reading of the table, ``foh`` default),
  ``tiebreak`` and optional ``source_model`` / ``target_model`` (``{num, den, delay}``;
  default: the vehicles' identified loops, eqs. 10.12-10.13).

Every field is checked at load; errors name the file, the field and the rule
(:class:`learnfly.config.ConfigError`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from gcs.arena import available_arenas, load_arena
from gcs.mission import (
    CONTROLLERS,
    Learning,
    Mission,
    _check_safety,
    _trajectory,
    check_sizes,
    load_profile,
    parse_learning,
    parse_run_fields,
    safe_stem,
)
from gcs.transfer import Plant
from learnfly.config import ConfigError, Section, load_yaml, raise_all
from learnfly.vehicle import available_vehicles, load_description

CASES = ("no_tl", "nominal", "uncertain")
LEARNT = ("next", "flown")
HOLDS = ("foh", "zoh", "tustin")
TIEBREAKS = ("none", "l2")
ALGORITHMS = ("s-ilc", "k-ilc")


@dataclass(frozen=True)
class MapSettings:
    n_num: int
    n_den: int
    dc_gain: float
    crossover: float
    hf_gain: float
    rel_num: float
    rel_den: float
    samples: int
    uncertainty_seed: int
    hold: str
    tiebreak: str
    G1: Plant  # source model (x_sp -> x)
    G2: Plant  # nominal target model


@dataclass(frozen=True)
class TransferMission:
    name: str
    source_file: str
    source: Mission  # the source phase as a plain mission (iterations = N_S)
    target: Mission  # one target case as a plain mission (iterations = N_T)
    e_pos_target: float
    learnt: str
    cases: tuple[str, ...]
    maps: MapSettings
    log_dir: str
    seed: int

    @property
    def N_S(self) -> int:
        return self.source.learning.iterations

    @property
    def N_T(self) -> int:
        return self.target.learning.iterations


def _learning(ls: Section, iterations: int) -> Learning:
    # each vehicle flies with its own identified loop (eqs. 10.12 / 10.13)
    return parse_learning(ls, iterations, algorithm="s-ilc", model_sources=("thesis",),
                          algorithms=ALGORITHMS)


def _vehicle(s: Section) -> tuple[str, str | None, str]:
    vehicle = s.text("vehicle", choices=available_vehicles())
    profile = None
    with s.collect():  # a bad profile is noted, the rest still checked
        profile = load_profile(s, vehicle)
    controller = s.text("controller", "px4", choices=CONTROLLERS)
    return vehicle, profile, controller


def _plant(s: Section, key: str, vehicle: str, profile: str | None) -> Plant:
    if s.has(key):
        p = s.section(key)
        num, den = p.raw("num"), p.raw("den")
        delay = p.number("delay", 0.0, min=0.0, max=2.0)
        p.finish()
        try:
            return Plant(tuple(num), tuple(den), delay)
        except (TypeError, ValueError) as exc:
            raise s.error(key, f"is not a proper model {{num, den, delay}}: {exc}") from exc
    s.raw(key, None)
    tg = load_description(vehicle, profile).targets
    if not tg.position_num:
        raise s.error(key, f"is missing and vehicle {vehicle!r} has no position-loop model "
                           "(targets.position_loop): give {num, den, delay}")
    return Plant(tuple(tg.position_num), tuple(tg.position_den), tg.position_delay)


def load_transfer_mission(path: str | Path) -> TransferMission:
    """Load and validate a transfer mission; raise :class:`ConfigError` naming the field."""
    path = Path(path)
    errors: list[ConfigError] = []
    s = Section(load_yaml(path), str(path), errors=errors)
    name = s.name("mission", safe_stem(path))
    arena = trajectory = None
    with s.collect():
        try:
            arena = load_arena(s.text("arena", "flyart", choices=available_arenas()))
        except ConfigError as exc:
            raise s.error("arena", f"could not be loaded: {exc}") from exc
    with s.collect():
        trajectory = _trajectory(s.section("trajectory"), path.parent)
    with s.collect():  # the rest depends on the vehicles: one block
        ls = s.section("learning", {})

        src = s.section("source")
        s_vehicle, s_profile, s_controller = _vehicle(src)
        N_S = src.integer("iterations", 5, min=1, max=50)
        e_target = src.number("e_pos_target", 0.05, min=0.0, max=1.0, min_exclusive=True)
        learnt = src.text("learnt", "next", choices=LEARNT)
        src.finish()

        tgt = s.section("target")
        t_vehicle, t_profile, t_controller = _vehicle(tgt)
        N_T = tgt.integer("iterations", 3, min=1, max=50)
        cases = tgt.raw("cases", list(CASES))
        if not (isinstance(cases, list) and cases and all(c in CASES for c in cases)
                and len(set(cases)) == len(cases)):
            raise tgt.error("cases", f"= {cases!r}, must be a non-empty list of distinct "
                                     f"{', '.join(CASES)}")
        tgt.finish()
        if t_vehicle == s_vehicle and t_profile == s_profile:
            raise tgt.error("vehicle", f"= {t_vehicle!r}: the target must differ from the source")

        learning = _learning(ls, N_S)

        tr = s.section("transfer", {})
        st = tr.section("structure", {})
        n_num = st.integer("num", 3, min=1, max=6)
        n_den = st.integer("den", 3, min=1, max=6)
        st.finish()
        if n_num > n_den:
            raise tr.error("structure", f"num = {n_num} > den = {n_den}: the map must be proper")
        wt = tr.section("weight", {})
        dc = wt.number("dc_gain", 40.0, min=1.0, min_exclusive=True)
        wc = wt.number("crossover", 2.0, min=0.0, min_exclusive=True)
        hf = wt.number("hf_gain", 0.99, min=0.0, max=1.0, min_exclusive=True)
        wt.finish()
        un = tr.section("uncertainty", {})
        rel_num = un.number("num", 0.15, min=0.0, max=0.9)
        rel_den = un.number("den", 0.10, min=0.0, max=0.9)
        samples = un.integer("samples", 100, min=0, max=2000)
        useed = un.integer("seed", 1, min=0)
        un.finish()
        hold = tr.text("hold", "foh", choices=HOLDS)
        tiebreak = tr.text("tiebreak", "none", choices=TIEBREAKS)
        G1 = _plant(tr, "source_model", s_vehicle, s_profile)
        G2 = _plant(tr, "target_model", t_vehicle, t_profile)
        tr.finish()
        maps = MapSettings(n_num, n_den, dc, wc, hf, rel_num, rel_den, samples, useed, hold,
                           tiebreak, G1, G2)

        rf = parse_run_fields(s, trajectory.altitude if trajectory is not None else 2.0)
        s.finish()
    if trajectory is not None and not errors:
        with s.collect():
            check_sizes(s.source, trajectory, learning)
    raise_all(s.source, errors)

    def phase(suffix: str, vehicle: str, profile, controller: str, iterations: int) -> Mission:
        lp = replace(learning, iterations=iterations)
        return Mission(f"{name}/{suffix}", str(path), vehicle, profile, arena, trajectory,
                       controller, lp, rf.settle_tolerance, rf.settle_hold, rf.settle_timeout,
                       "hover", rf.speed_limit, rf.margin, rf.takeoff_altitude, rf.log_dir,
                       rf.seed)

    source = phase("source", s_vehicle, s_profile, s_controller, N_S)
    target = phase("target", t_vehicle, t_profile, t_controller, N_T)
    _check_safety(source, s)
    return TransferMission(name, str(path), source, target, e_target, learnt, tuple(cases),
                           maps, rf.log_dir, rf.seed)


__all__ = ["CASES", "MapSettings", "TransferMission", "load_transfer_mission"]

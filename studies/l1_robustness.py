"""What the adaptive loop buys (thesis Remark 55, §10.4.1): a learnt table under new conditions.

Usage::

    python -m studies.l1_robustness                  # 4 S-ILC trials, seed 0
    python -m studies.l1_robustness --seeds 0 1 2 3 4 --json out.json   # spread

For each loop (stock PX4, L1-augmented PX4) the eight-shape (``missions/eight_antx_silc.yaml``:
Table 9.1's S-ILC, eq. 9.12) is learnt in-process on the nominal antx for ``--trials``
trials; the learnt table u^L (the update after the last trial, U_4 for 4 trials) is flown once,
without learning, under conditions the learning never saw:

* ``nominal``: the same vehicle (the repeatability of the learnt trial);
* ``payload``: +30 % mass, unknown to PX4 (MPC_THR_HOVER unchanged) and to the L1 model;
* ``wind``: a steady 1 m/s North air velocity (body drag c_D |v_a| v_a);
* ``adam0``: the other vehicle. On L1 it keeps the *antx* reference model (the point of
  Remark 55: different vehicles made to behave as one linear model), with adam0's own
  set-point link delay; stock PX4 flies adam0's own gains.

Prints e_pos (eq. 9.11) per condition and loop, and the ratio to the nominal repeat.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from learnfly.parallel import run_map

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "eight_antx_silc.yaml"
CONDITIONS = ("nominal", "payload", "wind", "adam0")


@dataclass(frozen=True)
class Learnt:
    controller: str
    e_pos: list[float]  # the learning trials
    U: np.ndarray  # u^L, (N, 2)


@dataclass(frozen=True)
class Check:
    controller: str
    condition: str
    U: np.ndarray
    seed: int = 0
    mass_scale: float = 1.3
    wind: float = 1.0  # m/s North


def _runner(vehicle: str, controller: str, seed: int, trials: int = 1):
    from gcs.inprocess import InProcessArena
    from gcs.links import InProcessLink
    from gcs.mission import load_mission
    from gcs.runner import MissionRunner

    m = load_mission(MISSION)
    m = replace(m, vehicle=vehicle, controller=controller,
                learning=replace(m.learning, iterations=trials))
    world = InProcessArena(vehicle, m.arena, seed=seed)
    world.run(1.0)
    return m, world, MissionRunner(m, InProcessLink(world), progress=lambda s: None)


def learn(controller: str, trials: int = 4, seed: int = 0) -> Learnt:
    """S-ILC on the nominal antx; returns the trials' e_pos and u^L."""
    from gcs.runner import thesis_model

    m, world, r = _runner("antx", controller, seed, trials)
    N = int(round(m.trajectory.duration / m.learning.t_ilc)) + 1
    model = thesis_model(m, N)
    r.take_off()
    r.select_controller(controller)
    U0 = m.trajectory.position(model.input_times())[:, :2]
    res = r.learn_trials(U0, model, trials, final_update=True)
    _no_fallback(world, controller, "learning")
    return Learnt(controller, [float(e) for e in res.e_pos], np.asarray(res.U_next))


def _learn(args: tuple[str, int, int]) -> Learnt:
    return learn(*args)


def fly_check(c: Check) -> float:
    """Fly u^L once under ``c.condition``; e_pos [m]."""
    from fcc.adaptive.l1 import L1Augmentation, L1Design
    from fcc.controllers import VehicleModel
    from gcs.runner import thesis_model

    vehicle = "adam0" if c.condition == "adam0" else "antx"
    m, world, r = _runner(vehicle, c.controller, c.seed)
    body = world.sim.body
    if c.condition == "payload":
        body.params = replace(body.params, mass=body.params.mass * c.mass_scale)
    elif c.condition == "wind":
        body.wind = np.array([c.wind, 0.0, 0.0])
    r.take_off()
    r.select_controller(c.controller)
    if c.controller == "l1" and vehicle != "antx":
        # Remark 55: the antx reference model on the other vehicle (its own link delay)
        antx = VehicleModel.load("antx")
        own = world.fcc.controller.model
        world.fcc.controller.core = L1Augmentation(
            L1Design.from_params(antx.px4, delay=own.setpoint_delay))
    r.settle_at(m.trajectory.start)
    # the lifted model only sets the table's time grid (t_ILC, shift m): eq. 9.12 for both
    model = thesis_model(replace(m, vehicle="antx"), len(c.U))
    trial = r.fly_trial(0, c.U, model)
    _no_fallback(world, c.controller, c.condition)
    return float(trial.e_pos)


def _no_fallback(world, controller: str, what: str) -> None:
    if world.fcc.controller.name != controller:
        raise RuntimeError(f"{what}: the FCC fell back from {controller} to "
                           f"{world.fcc.controller.name}: {world.fcc.events[-1:]}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=int, default=4, help="S-ILC learning trials (4)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0],
                   help="arena seeds (0); several: mean +- std over them")
    p.add_argument("--workers", type=int, default=1, help="parallel flights (1)")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    a = p.parse_args(argv)
    per_seed = {s: one_seed(a.trials, s, a.workers) for s in a.seeds}
    for s, table in per_seed.items():
        print(format_seed(table, a.trials, s))
    if len(a.seeds) > 1:
        print(format_spread(per_seed))
    if a.json is not None:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({str(s): t for s, t in per_seed.items()}, indent=1))
        print(f"wrote {a.json}")
    return 0


def one_seed(trials: int, seed: int, workers: int) -> dict[str, dict]:
    """``{controller: {"learning": [...], condition: e_pos}}`` for one seed."""
    learnt = run_map(_learn, [("px4", trials, seed), ("l1", trials, seed)], workers=workers)
    checks = [Check(L.controller, cond, L.U, seed) for L in learnt for cond in CONDITIONS]
    e = run_map(fly_check, checks, workers=workers)
    table: dict[str, dict] = {L.controller: {"learning": L.e_pos} for L in learnt}
    for c, v in zip(checks, e, strict=True):
        table[c.controller][c.condition] = v
    return table


def format_seed(table: dict[str, dict], trials: int, seed: int) -> str:
    out = [f"learnt table u^L (S-ILC, {trials} trials on nominal antx, seed {seed}) flown "
           "once per condition; e_pos [cm] (ratio to the nominal repeat)"]
    for k in ("px4", "l1"):
        out.append(f"  learning on {k}: " + ", ".join(f"{100 * x:.2f}"
                                                    for x in table[k]["learning"]))
    out.append(f"{'condition':<10}{'stock PX4':>18}{'L1':>18}")
    for cond in CONDITIONS:
        row = [f"{100 * table[k][cond]:7.2f} ({table[k][cond] / table[k]['nominal']:4.2f})"
               for k in ("px4", "l1")]
        out.append(f"{cond:<10}{row[0]:>18}{row[1]:>18}")
    return "\n".join(out)


def format_spread(per_seed: dict[int, dict]) -> str:
    out = [f"over seeds {list(per_seed)}: e_pos [cm] mean +- std (ratio to nominal, mean)",
           f"{'condition':<10}{'stock PX4':>24}{'L1':>24}"]
    for cond in CONDITIONS:
        cells = []
        for k in ("px4", "l1"):
            v = np.array([t[k][cond] for t in per_seed.values()])
            r = np.array([t[k][cond] / t[k]["nominal"] for t in per_seed.values()])
            cells.append(f"{100 * v.mean():6.2f} +- {100 * v.std(ddof=1):4.2f} ({r.mean():4.2f})")
        out.append(f"{cond:<10}{cells[0]:>24}{cells[1]:>24}")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())

"""The batched, tracking-only mission runner: the learning trials of one mission (thesis
§9.4, Algorithm 3) for N perturbed vehicles at once on :class:`fcu_sim.batch.Batch`.

It is the in-process arena of :mod:`gcs.inprocess` cut down to what the learning sees:

* every member starts **hovering at the trajectory start** (armed, OFFBOARD, through its
  own commander, then packed with :meth:`Batch.from_simulations`) and hovers there
  :data:`SETTLE_S` seconds before each trial (a fixed time, so a member's flight does not
  depend on the other members);
* trial j streams each member's own table U_j as the FCC plays it
  (:meth:`fcc.core.FccCore.step` on a table): sample k sent at t_s + k t_ILC, zero-order
  hold, the last sample holding, altitude at the mission's, yaw 0, through the vehicle's
  set-point link delay; after the trial the members hold the start again;
* what stands for the mocap: the members' **true positions sampled at the model's output
  times plus white noise of the mocap's std** (the run's draw, else the arena's
  ``mocap.position_std``): the arena's GCS interpolates the mocap frames at the output
  times, and a frame is the truth at its capture time plus that noise. The FCU's own
  vision fixes (the vehicle file's rate and latency) get the same std;
* e_pos, the learner (one per member: :func:`gcs.trials.make_learner`, the nominal
  model), the reference and the arena check of U_{j+1} are :mod:`gcs.runner`'s.

Omitted against ``gcs fly --inprocess``: take-off and landing, the FCC (its geofence,
its GCS watchdog, its adaptive controllers: ``controller: px4`` only), MAVLink and the
mocap transport (float32 payloads, the FCC's 250 Hz tick: a table sample reaches the FCU
up to one tick later there), the mocap's dropouts and occlusions, trial health checks and
repeats, the settle-until-still wait (the members settle a fixed time) and everything
:mod:`fcu_sim.batch` omits (commander, failsafes). A member whose table leaves the arena
or whose flight diverges stops learning (it flies on, unrecorded, in the batch).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fcu_sim.batch import Batch
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.harness import Simulation
from fcu_sim.vehicle import load_vehicle
from gcs import trials as trial_defs
from gcs.learning import LiftedModel, e_pos
from gcs.mission import Mission
from gcs.trials import MissionAbortedError, RunResult, Trial
from learnfly.px4 import NavState
from learnfly.records import IterationRecord

SETTLE_S = 8.0  # s hovering at the start before every trial (the arena: settle + lead; a
# wind needs ~8 s to bring every member of sweep_antx within the 5 cm settle tolerance)
RECORD_S = 0.01  # s between recorded true states (the arena's 100 Hz mocap)
ENGAGE_S = 0.5  # s of the single-vehicle harness to arm and enter OFFBOARD in the air
MOCAP_STREAM = 7  # the measurement noise's generator: default_rng([seed, MOCAP_STREAM])


@dataclass(frozen=True)
class Member:
    """One perturbed vehicle of a batch: its sim seed, the body factors of
    :meth:`fcu_sim.vehicle.Vehicle.perturbed`, a steady wind (NED north, east [m/s]) and the
    mocap position std [m] (None: the arena's)."""

    seed: int
    body: dict[str, Any] = field(default_factory=dict)
    wind: tuple[float, float] = (0.0, 0.0)
    mocap_noise: float | None = None


@dataclass
class MemberRun:
    """A member's trials (:class:`gcs.trials.RunResult`), why it stopped (``"ok"``), its
    horizontal truth error at each trial start [m], the ``stop`` records of its trials and,
    with ``record_truth``, its true states (t (S,), x (S, 17))."""

    member: Member
    result: RunResult
    status: str = "ok"
    settle_error: list[float] = field(default_factory=list)
    records: list[IterationRecord] = field(default_factory=list)
    truth_t: np.ndarray | None = None
    truth_x: np.ndarray | None = None
    sim_seconds: float = 0.0  # the member's flight, from the engage to the last trial


def mocap_std(mission: Mission, member: Member) -> float:
    return mission.arena.mocap.position_std if member.mocap_noise is None else \
        float(member.mocap_noise)


def hovering(mission: Mission, member: Member) -> Simulation:
    """The member's single-vehicle simulation hovering at the trajectory start, armed and
    in OFFBOARD (engaged after ~20 ms, holding there), the set-point link drained, at
    sim time :data:`ENGAGE_S`; its wind and vision noise set."""
    v = load_vehicle(mission.vehicle, mission.profile).perturbed(**member.body)
    v = dataclasses.replace(v, vision=dataclasses.replace(
        v.vision, position_std=mocap_std(mission, member)))
    start = mission.trajectory.start
    x0 = np.zeros(17)
    x0[:3], x0[6], x0[13:17] = start, 1.0, v.body.hover_omega()
    sim = Simulation(v, seed=member.seed, x0=x0)
    sim.body.on_ground = False
    sim.body.wind = np.array([member.wind[0], member.wind[1], 0.0])  # NED air, m/s
    ok, why = sim.commander.arm(sim.t, True)
    if not ok:
        raise MissionAbortedError(f"batch member seed {member.seed}: arming refused: {why}")
    hold = TrajectorySetpoint.hold(start, 0.0)
    while sim.nav_state != NavState.OFFBOARD:  # needs a set-point and a local position
        if sim.t > ENGAGE_S / 2:
            raise MissionAbortedError(f"batch member seed {member.seed}: OFFBOARD refused")
        sim.send(hold, delayed=False)
        sim.run(0.01)
        sim.commander.set_mode(NavState.OFFBOARD, sim.t)
    sim.run(ENGAGE_S - sim.t)  # past the link delay: nothing in flight when packed
    return sim


class _Recorder:
    """The members' true states, every :data:`RECORD_S` (kept only with ``keep``)."""

    def __init__(self, batch: Batch, keep: bool):
        self.batch, self.keep = batch, keep
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []

    def run(self, seconds: float) -> tuple[np.ndarray, np.ndarray]:
        t0 = self.batch.t
        x = self.batch.run(seconds, record_every=RECORD_S)
        t = t0 + RECORD_S * np.arange(1, x.shape[1] + 1)
        if self.keep:
            self.t.append(t)
            self.x.append(x)
        return t, x


def _rows(mission: Mission, U: np.ndarray) -> np.ndarray:
    """Tables (N, n, 2) as set-point rows (N, n, 4): north, east, the mission's down, yaw 0."""
    rows = np.zeros(U.shape[:2] + (4,))
    rows[..., :2] = U
    rows[..., 2] = -mission.trajectory.altitude
    return rows


def fly_batch(mission: Mission, members: Sequence[Member], trials: int, *,
              model: LiftedModel | None = None, record_truth: bool = False,
              progress: Callable[[str], None] | None = None) -> list[MemberRun]:
    """Fly ``trials`` learning trials of ``mission`` with every member (module docstring):
    settle, fly U_j, measure, learn U_{j+1} per member (Algorithm 3)."""
    if mission.controller != "px4":
        raise MissionAbortedError(f"the batch runner flies controller: px4 only (the FCC's "
                                  f"{mission.controller!r} is not in the batch)")
    if not members:
        raise ValueError("fly_batch: no members")
    say = progress or (lambda _: None)
    lp = mission.learning
    model = model or trial_defs.thesis_model(mission, trial_defs.n_samples(mission))
    U0 = trial_defs.first_table(mission, model)
    trial_defs.check_table(mission, U0)
    runs = [MemberRun(mb, RunResult(mission.name, lp.algorithm, model,
                                    tags={"seed": mb.seed, "runner": "batch"}))
            for mb in members]
    learners = [trial_defs.make_learner(mission, model) for _ in members]
    rngs = [np.random.default_rng([mb.seed, MOCAP_STREAM]) for mb in members]
    stds = np.array([mocap_std(mission, mb) for mb in members])
    batch = Batch.from_simulations([hovering(mission, mb) for mb in members])
    rec = _Recorder(batch, record_truth)
    start = mission.trajectory.start
    hold = np.tile(_rows(mission, start[None, None, :2]), (len(members), 1, 1))
    U = np.tile(U0, (len(members), 1, 1))
    for j in range(trials):
        rec.run(SETTLE_S)
        flying = [k for k, r in enumerate(runs) if r.status == "ok"]
        if not flying:
            break
        for k in flying:
            runs[k].settle_error.append(float(np.linalg.norm(batch.x[k, :2] - start[:2])))
        t_s = batch.t
        batch.set_stream(_rows(mission, U), lp.t_ilc)
        t_out = model.output_times(t_s)
        t, x = rec.run(math.ceil((t_out[-1] - t_s) / RECORD_S) * RECORD_S + RECORD_S)
        batch.set_stream(hold, lp.t_ilc)
        Y_d = trial_defs.reference(mission, t_out, t_s)
        for k in flying:
            _measure_and_learn(mission, model, runs[k], learners[k], j, U, k, t_s, t_out,
                               t, x[k], rngs[k], stds[k], last=j + 1 >= trials,
                               now=batch.t, Y_d=Y_d)
        e = [r.result.trials[-1].e_pos for r in runs if len(r.result.trials) > j]
        say(f"batch: trial j = {j}: {len(e)} members, median e_pos "
            f"{100 * float(np.median(e)) if e else math.nan:.2f} cm")
    for r in runs:
        r.sim_seconds = batch.t
    if record_truth:
        t_all, x_all = np.concatenate(rec.t), np.concatenate(rec.x, axis=1)
        for k, r in enumerate(runs):
            r.truth_t, r.truth_x = t_all, x_all[k]
    return runs


def _measure_and_learn(mission: Mission, model: LiftedModel, run: MemberRun, learner,
                       j: int, U: np.ndarray, k: int, t_s: float, t_out: np.ndarray,
                       t: np.ndarray, x: np.ndarray, rng: np.random.Generator, std: float,
                       *, last: bool, now: float, Y_d: np.ndarray) -> None:
    """One member's measurement of trial j (truth at the output times + mocap noise), its
    e_pos and, unless ``last``, U_{j+1} (written into ``U[k]``)."""
    Y = np.column_stack([np.interp(t_out, t, x[:, a]) for a in (0, 1)])
    Y = Y + rng.normal(0.0, std, Y.shape)
    if not np.all(np.isfinite(Y)):
        run.status = f"error: trial {j}: the flight diverged (non-finite positions)"
        return
    trial = Trial(j, t_s, U[k].copy(), Y, Y_d, e_pos(Y, Y_d))
    run.result.trials.append(trial)
    U_next = U[k]
    if learner is not None and not last:
        w0 = time.perf_counter()
        U_next = np.asarray(learner.update(trial.U, trial.Y, trial.Y_d).U_next)
        trial.update_seconds = time.perf_counter() - w0
        try:
            trial_defs.check_table(mission, U_next)
        except MissionAbortedError as exc:
            run.status = f"MissionAbortedError: {exc}"
        else:
            U[k] = U_next
    run.records.append(trial_defs.iteration_record(mission, model, trial, U_next, now, last,
                                        run.result.tags))
    run.result.U_next = U_next


__all__ = ["ENGAGE_S", "Member", "MemberRun", "RECORD_S", "SETTLE_S", "fly_batch", "hovering",
           "mocap_std"]

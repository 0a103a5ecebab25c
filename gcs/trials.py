"""What a learning trial is, apart from how it is flown: the trial and run records, the
mission's tables (N, U_0, the reference Y_d at the output times), the arena check of a learnt
table, the lifted model of eq. (9.12) / (10.13) and the learner (thesis §9.4, Algorithm 3).

Shared by the arena's :class:`gcs.runner.MissionRunner` and the batched runner
(:mod:`gcs.batch_runner`); :mod:`gcs.runner` re-exports every name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from gcs.learning import LiftedModel, lift_continuous
from gcs.learning.factory import build_learner
from gcs.mission import Mission
from gcs.trial_health import TrialHealth
from learnfly.commands import ARENA_MARGIN
from learnfly.records import IterationRecord
from learnfly.vehicle import load_description


class MissionAbortedError(RuntimeError):
    """The mission stopped before its end (the reason says why); the log is kept."""


class InvalidTrialError(MissionAbortedError):
    """A trial stayed invalid (:mod:`gcs.trial_health`) after its repeats: nothing was
    learnt from it (``gcs fly`` exits 3)."""


@dataclass
class Trial:
    j: int
    t_start: float
    U: np.ndarray  # (N, 2) applied set-points, north/east
    Y: np.ndarray  # (N, 2) measured at the output times
    Y_d: np.ndarray  # (N, 2)
    e_pos: float
    update_seconds: float = math.nan
    health: TrialHealth | None = None  # None: the link cannot tell


@dataclass
class RunResult:
    """The trials of one phase, the table after the last one, and the phase's tags."""

    mission: str
    algorithm: str
    model: LiftedModel
    trials: list[Trial] = field(default_factory=list)
    U_next: np.ndarray | None = None
    tags: dict = field(default_factory=dict)

    @property
    def e_pos(self) -> list[float]:
        return [t.e_pos for t in self.trials]


def thesis_model(mission: Mission, n_samples: int) -> LiftedModel:
    """Lift the vehicle's identified closed loop (eqs. 9.12 / 10.13) at t_ILC, both axes."""
    v = load_description(mission.vehicle, mission.profile)
    tg = v.targets
    if not tg.position_num:
        raise MissionAbortedError(f"vehicle {v.name} ({v.profile}) has no position-loop model; "
                             "use learning.model.source: identified")
    sys = control.tf(list(tg.position_num), list(tg.position_den))
    return lift_continuous(sys, mission.learning.t_ilc, n_samples, delay=tg.position_delay,
                           n_axes=2)


def n_samples(mission: Mission) -> int:
    """Samples N of the mission's tables: the trajectory at t_ILC, both ends included."""
    return int(round(mission.trajectory.duration / mission.learning.t_ilc)) + 1


def first_table(mission: Mission, model: LiftedModel) -> np.ndarray:
    """U_0 = the reference at the input times (N, 2) north/east."""
    return mission.trajectory.position(model.input_times())[:, :2]


def reference(mission: Mission, t_out: np.ndarray, t_s: float) -> np.ndarray:
    """Y_d: the reference at the output times ``t_out`` of a trial started at ``t_s``."""
    return mission.trajectory.position(np.asarray(t_out) - t_s)[:, :2]


def check_table(mission: Mission, U: np.ndarray) -> None:
    """Learnt set-points must stay inside the arena, with the FCC's braking margin (else
    the FCC would refuse the table). (They may move faster than the vehicle: in the
    serial arrangement they are set-points, not a path to fly.)"""
    p = np.column_stack([U, np.full(len(U), -mission.trajectory.altitude)])
    for q in p:
        if not np.all(np.isfinite(q)) or not mission.arena.contains(q, ARENA_MARGIN):
            raise MissionAbortedError(f"the learnt set-points leave the arena at "
                                      f"{np.round(q, 2).tolist()}: not flying them")


def learning_params(mission: Mission) -> dict:
    lp = mission.learning
    return {"P0": lp.P0, "R": lp.R, "Q": lp.Q, "W_e": lp.W_e, "W_du": lp.W_du, "W_u": lp.W_u,
            "accel_max": lp.accel_max}


def make_learner(mission: Mission, model: LiftedModel):
    return build_learner(mission.learning.algorithm, model, learning_params(mission))


def iteration_record(m: Mission, model: LiftedModel, trial: Trial, U_next: np.ndarray,
                     t: float, last: bool, tags: dict | None = None) -> IterationRecord:
    """The ``stop`` record of a trial: everything ``gcs learn`` needs to redo the update
    from the log (principle 5)."""
    return IterationRecord(
        t, trial.j, "stop", mission=m.name, algorithm=m.learning.algorithm,
        t_ilc=model.t_ilc, shift=model.shift, delay_steps=model.delay_steps,
        markov=np.asarray(model.markov), params=learning_params(m), t_start=trial.t_start,
        U_j=trial.U, Y_j=trial.Y, Y_d=trial.Y_d, e_pos=trial.e_pos,
        U_next=np.asarray(U_next), update_seconds=trial.update_seconds, last=bool(last),
        tags=dict(tags or {}) | ({} if trial.health is None else
                                 {"health": trial.health.summary()[:256],
                                  "valid": trial.health.valid}))

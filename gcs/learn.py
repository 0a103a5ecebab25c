"""``gcs learn RUN.mcap``: redo the offline learning from the log alone (principle 5).

Rebuilds the lifted model and the learner from the iteration records, replays the updates
of the trials in order (K-ILC carries its filter state across trials), and compares each
``U_{j+1}`` with the one the runner flew.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.flightlog import read_iterations
from gcs.learning import LiftedModel
from gcs.learning.factory import build_learner


@dataclass(frozen=True)
class Relearned:
    j: int
    U_next: np.ndarray  # recomputed
    U_logged: np.ndarray  # what the runner used for trial j + 1
    max_abs_diff: float


def learner_from_record(rec: dict):
    model = LiftedModel(np.asarray(rec["markov"], dtype=float), float(rec["t_ilc"]),
                        int(rec["shift"]), int(rec.get("delay_steps", 0)))
    learner = build_learner(rec["algorithm"], model, rec["params"])
    if learner is None:
        raise ValueError("iteration records of algorithm 'none': nothing to learn")
    return learner


def stop_records(path) -> list[dict]:
    recs = [r for r in read_iterations(path) if r.get("phase") == "stop" and "U_j" in r]
    if not recs:
        raise ValueError(f"{path}: no iteration records (was the run logged by gcs fly?)")
    return sorted(recs, key=lambda r: r["j"])


def relearn(path) -> list[Relearned]:
    """Recompute ``U_{j+1}`` for every logged trial that was followed by an update."""
    recs = stop_records(path)
    learner = learner_from_record(recs[0])
    out = []
    for rec in recs:
        if rec.get("last"):
            break
        step = learner.update(np.asarray(rec["U_j"]), np.asarray(rec["Y_j"]),
                              np.asarray(rec["Y_d"]))
        U_log = np.asarray(rec["U_next"])
        out.append(Relearned(rec["j"], np.asarray(step.U_next), U_log,
                             float(np.max(np.abs(np.asarray(step.U_next) - U_log)))))
    return out

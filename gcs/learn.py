"""``gcs learn RUN.mcap``: redo the offline learning from the log alone (principle 5).

Reads the ``/iteration`` records as :class:`learnfly.records.IterationRecord` (a malformed
record is a :class:`gcs.flightlog.LogError` naming the field), rebuilds the lifted model and
the learner from the first trial's record, replays the updates of the trials in order
(K-ILC carries its filter state across trials) and compares each recomputed ``U_{j+1}``
with the one the runner flew. A transfer-mission log is replayed per ``case``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs.flightlog import LogError, iteration_records, read_run_log
from gcs.flightlog.schemas import ITERATION_TOPIC
from gcs.learning import LiftedModel
from gcs.learning.factory import Learner, build_learner
from learnfly.records import IterationRecord


@dataclass(frozen=True)
class Relearned:
    """One replayed update: trial ``j``, the recomputed and the flown ``U_{j+1}``."""

    j: int
    U_next: np.ndarray  # recomputed
    U_logged: np.ndarray  # what the runner used for trial j + 1
    max_abs_diff: float  # m
    case: str | None = None  # transfer-mission case; None for a learning mission


def learner_from_record(rec: IterationRecord) -> Learner:
    """The learner the runner used, from a ``stop`` record's model and parameters."""
    try:
        model = LiftedModel(rec.markov, rec.t_ilc, rec.shift, rec.delay_steps)
        learner = build_learner(rec.algorithm, model, rec.params)
    except KeyError as exc:
        raise LogError(f"/iteration record of trial j = {rec.j}: field 'params' lacks "
                       f"{exc.args[0]!r}") from None
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise LogError(f"/iteration record of trial j = {rec.j}: {exc}") from None
    if learner is None:
        raise LogError("iteration records of algorithm 'none': nothing to learn")
    return learner


def trials(path: str | Path) -> list[IterationRecord]:
    """The ``stop`` records of a run's trials, in trial order (one learning mission, or
    every case of a transfer mission, each case in order)."""
    return load_trials(path)[0]


def truncation_note(path: str | Path) -> str | None:
    """``"<path>: truncated at t = ... s (sim time) ..."`` for a cut log, else None."""
    return read_run_log(path, topics={ITERATION_TOPIC}).truncation()


def load_trials(path: str | Path) -> tuple[list[IterationRecord], str | None]:
    """:func:`trials` and the log's :meth:`~gcs.flightlog.LogData.truncation` note (the
    trials of a cut log are those whose ``stop`` record is complete)."""
    log = read_run_log(path, topics={ITERATION_TOPIC})
    recs = [r for r in iteration_records(path, log) if r.phase == "stop"]
    bare = [r.j for r in recs if not r.has_learning]
    if bare and len(bare) < len(recs):
        raise LogError(f"{path}: the stop records of trials j = {bare} have no learning "
                       f"data (field 'U_j' is missing) while the others have")
    recs = [r for r in recs if r.has_learning]
    if not recs:
        raise LogError(f"{path}: no iteration records of a complete trial (was the run "
                       f"logged by gcs fly?"
                       f"{' ' + log.truncation() if not log.complete else ''})")
    return sorted(recs, key=lambda r: (str(r.tags.get("case", "")), r.j)), log.truncation()


def stop_records(path: str | Path) -> list[dict]:
    """:func:`trials` as dicts (``IterationRecord.to_dict``), for callers that index."""
    return [r.to_dict() for r in trials(path)]


def _same_learner(recs: list[IterationRecord]) -> None:
    """The learner is built once, from the first trial: the others must agree with it."""
    r0 = recs[0]
    for r in recs[1:]:
        for name in ("algorithm", "t_ilc", "shift", "delay_steps", "params", "markov"):
            a, b = getattr(r0, name), getattr(r, name)
            same = (a.shape == b.shape and np.array_equal(a, b)) if name == "markov" \
                else a == b
            if not same:
                raise LogError(f"/iteration record of trial j = {r.j}: field {name!r} "
                               f"differs from trial j = {r0.j}'s (one learner per run)")


def relearn(path: str | Path) -> list[Relearned]:
    """Recompute ``U_{j+1}`` for every logged trial that was followed by an update."""
    groups: dict[str | None, list[IterationRecord]] = {}
    for r in trials(path):
        groups.setdefault(r.tags.get("case"), []).append(r)
    out = []
    for case, recs in groups.items():
        js = [r.j for r in recs]
        if js != list(range(js[0], js[0] + len(js))) or js[0] != 0:
            raise LogError(f"{path}: trials j = {js}{'' if case is None else f' of {case}'}"
                           " are not 0, 1, 2, ...: the updates cannot be replayed in order")
        _same_learner(recs)
        learner = learner_from_record(recs[0])
        for rec in recs:
            if rec.last:
                break
            try:
                step = learner.update(rec.U_j, rec.Y_j, rec.Y_d)
            except (ValueError, TypeError, ArithmeticError, np.linalg.LinAlgError) as exc:
                raise LogError(f"/iteration record of trial j = {rec.j}: the update fails on "
                               f"its data: {' '.join(str(exc).split())[:160]}") from None
            U = np.asarray(step.U_next)
            if U.shape != rec.U_next.shape:
                raise LogError(f"/iteration record of trial j = {rec.j}: field 'U_next' has "
                               f"shape {rec.U_next.shape}, the update gives {U.shape}")
            out.append(Relearned(rec.j, U, rec.U_next,
                                 float(np.max(np.abs(U - rec.U_next))), case))
    return out

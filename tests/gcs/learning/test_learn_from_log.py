"""``gcs learn`` from a log alone: typed records written by FlightLog.log_iteration,
read back as IterationRecords, every U_{j+1} reproduced to 1e-9 m (S-ILC and K-ILC,
whose filter state crosses trials); a hostile or truncated /iteration record is an error
that names the field, not a traceback."""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest
from mcap.writer import Writer

from gcs.cli import main as gcs_main
from gcs.flightlog import FlightLog, LogError
from gcs.learn import relearn, trials
from gcs.learning import lift_continuous
from gcs.learning.factory import build_learner
from gcs.review import review
from learnfly.records import IterationRecord

G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])  # eq. (9.12)
PARAMS = {"P0": 0.1, "R": 1e-4, "Q": 1e-5, "W_e": 1.0, "W_du": 0.01, "W_u": 0.0,
          "accel_max": 4.0}
N_TRIALS = 4


def _fly(path: Path, algorithm: str, seed: int = 0) -> list[np.ndarray]:
    """A runner's loop on the lifted model with a repeating disturbance and noise; every
    trial logged as the runner logs it. Returns the U_j flown."""
    model = lift_continuous(G912, 0.05, 60, delay=0.25, n_axes=2)
    learner = build_learner(algorithm, model, PARAMS)
    rng = np.random.default_rng(seed)
    t = model.output_times()
    Y_d = np.column_stack([np.sin(0.6 * t), 0.5 * np.sin(1.2 * t)])
    D = 0.1 * np.column_stack([np.cos(t), np.sin(t)])
    U, flown = Y_d.copy(), []
    with FlightLog(path.parent, name=path.name) as log:
        for j in range(N_TRIALS):
            t0 = 10.0 * j
            log.log_iteration(IterationRecord(t0, j, "start"))
            Y = model.apply(U) + D + 1e-3 * rng.standard_normal(U.shape)
            last = j + 1 == N_TRIALS
            U_next = U if last else np.asarray(learner.update(U, Y, Y_d).U_next)
            flown.append(U)
            log.log_iteration(IterationRecord(
                t0 + 9.0, j, "stop", mission="test", algorithm=algorithm, t_ilc=model.t_ilc,
                shift=model.shift, delay_steps=model.delay_steps, markov=model.markov,
                params=PARAMS, t_start=t0, U_j=U, Y_j=Y, Y_d=Y_d,
                e_pos=float(np.mean(np.linalg.norm(Y - Y_d, axis=1))), U_next=U_next,
                update_seconds=None if last else 1e-3, last=last))
            U = U_next
    return flown


@pytest.mark.parametrize("algorithm", ["s-ilc", "k-ilc"])
def test_gcs_learn_reproduces_every_update(tmp_path, algorithm):
    path = tmp_path / "run.mcap"
    flown = _fly(path, algorithm)
    rows = relearn(path)
    assert [r.j for r in rows] == list(range(N_TRIALS - 1))
    assert max(r.max_abs_diff for r in rows) <= 1e-9
    for r in rows:  # and U_{j+1} is the table that trial j + 1 flew
        np.testing.assert_array_equal(r.U_logged, flown[r.j + 1])
    recs = trials(path)
    assert all(isinstance(r, IterationRecord) for r in recs)
    assert math.isnan(recs[-1].update_seconds) and recs[-1].last
    text, report = review(path, tmp_path / "review")
    assert text.count("\n") == 1 + N_TRIALS and report.is_file()


def _hostile_log(path: Path, records: list[dict]) -> None:
    """An MCAP whose /iteration channel holds ``records`` as they are (any writer)."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("learnfly.Iteration", "jsonschema", b"{}")
        cid = w.register_channel("/iteration", "json", sid)
        for r in records:
            t = r.get("t", 0.0)
            t_ns = round(t * 1e9) if isinstance(t, float | int) else 0
            w.add_message(cid, t_ns, json.dumps(r).encode(), t_ns)
        w.finish()


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> list[dict]:
    path = tmp_path_factory.mktemp("good") / "run.mcap"
    _fly(path, "s-ilc")
    return [r.to_dict() for r in trials(path)]


def _drop(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


@pytest.mark.parametrize("mutate, field", [
    (lambda d: _drop(d, "U_next"), "U_next"),
    (lambda d: _drop(d, "t_ilc"), "t_ilc"),
    (lambda d: {**d, "j": "one"}, "j"),
    (lambda d: {**d, "U_j": d["U_j"][:-1]}, "U_j"),  # one shape for U_j, Y_j, Y_d
    (lambda d: {**d, "Y_j": [[0.0, "x"]] * len(d["Y_j"])}, "Y_j"),
    (lambda d: {**d, "markov": [[1e400]]}, "markov"),  # inf in the file
    (lambda d: {**d, "params": [1, 2]}, "params"),
    (lambda d: {**d, "params": _drop(d["params"], "R")}, "params"),
    (lambda d: {**d, "algorithm": 3}, "algorithm"),
    (lambda d: {**d, "phase": "middle"}, "phase"),
])
def test_hostile_record_is_a_clear_error(tmp_path, good, capsys, mutate, field):
    recs = [dict(r) for r in good]
    recs[1] = mutate(recs[1])
    path = tmp_path / "bad.mcap"
    _hostile_log(path, recs)
    with pytest.raises(LogError, match=field):
        relearn(path)
    assert gcs_main(["learn", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gcs learn: ") and field in err and "Traceback" not in err


def test_truncated_trial_list_is_a_clear_error(tmp_path, good, capsys):
    """A stop record reduced to its marker, and a trial missing from the sequence."""
    recs = [dict(r) for r in good]
    bare = {k: recs[1][k] for k in ("t", "j", "phase")}
    _hostile_log(tmp_path / "a.mcap", [recs[0], bare, *recs[2:]])
    with pytest.raises(LogError, match="'U_j' is missing"):
        relearn(tmp_path / "a.mcap")
    _hostile_log(tmp_path / "b.mcap", [recs[0], *recs[2:]])
    with pytest.raises(LogError, match=r"trials j = \[0, 2, 3\]"):
        relearn(tmp_path / "b.mcap")
    _hostile_log(tmp_path / "c.mcap", [])
    assert gcs_main(["review", str(tmp_path / "c.mcap")]) == 2
    assert "no iteration records" in capsys.readouterr().err

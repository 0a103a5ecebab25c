"""``gcs sweep MISSION.yaml --batch``: the sweep's runs (the same draws,
:func:`gcs.sweep.specs`) flown by the batched tracking-only runner
(:mod:`gcs.batch_runner`) instead of one full in-process arena each.

The runs are split into batches of ``batch_size`` members; one batch flies in this process
(numba's threads on every core), several go through :func:`learnfly.parallel.run_map`
(local processes or Dask). Each run gets its ``result.json`` (the keys of
:func:`gcs.sweep.run_one`, plus ``runner: batch`` and the trial starts' settle errors) and
a ``run.mcap`` with its truth at ``sweep.truth_hz``, its trials' iteration records and the
runner's events. The members are independent: a run's numbers do not depend on the batch
it flew in.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs.sweep import RunSpec

#: what the report says the batched runner leaves out (docs/sweep.md)
OMITS = ("take-off and landing, the FCC (its table player is reproduced, its watchdogs and "
         "geofence are not), MAVLink and the mocap transport (the GCS's measurement is the "
         "truth at the output times plus the drawn mocap noise), mocap dropouts, trial "
         "health checks and repeats, the commander's modes and failsafes; each trial "
         "starts after a fixed hover at the start")


@dataclass(frozen=True)
class BatchChunk:
    """One map item: runs of one sweep flown as one batch (picklable)."""

    mission_file: str
    trials: int
    runs: tuple[RunSpec, ...]
    mcap: bool = True


def chunks(items: list[RunSpec], mission_file: str, trials: int, size: int | None,
           mcap: bool = True) -> list[BatchChunk]:
    """Split the runs into batches of ``size`` members (None: one batch)."""
    size = size or len(items)
    return [BatchChunk(str(mission_file), trials, tuple(items[i:i + size]), mcap)
            for i in range(0, len(items), size)]


def fly_chunk(chunk: BatchChunk, progress: Callable[[str], None] | None = None
              ) -> list[dict[str, Any]]:
    """Fly one batch of runs; write each run's ``result.json`` (and ``run.mcap``)."""
    from gcs.batch_runner import Member, fly_batch
    from gcs.mission import load_mission

    w0, c0 = time.perf_counter(), time.process_time()
    m = load_mission(chunk.mission_file)
    m = dataclasses.replace(m, learning=dataclasses.replace(m.learning,
                                                            iterations=chunk.trials))
    members = [Member(s.seed, dict(s.body), tuple(s.wind), s.mocap_noise) for s in chunk.runs]
    flown = fly_batch(m, members, chunk.trials, record_truth=chunk.mcap, progress=progress)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    out = []
    for spec, run in zip(chunk.runs, flown, strict=True):
        res: dict[str, Any] = {
            "index": spec.index, "seed": spec.seed, "body": spec.body, "wind": list(spec.wind),
            "mocap_noise": spec.mocap_noise, "e_pos": [float(e) for e in run.result.e_pos],
            "status": run.status, "runner": "batch",
            "settle_error": run.settle_error,
            "sim_seconds": run.sim_seconds,
            "wall_seconds": wall / len(chunk.runs), "batch_wall_seconds": wall,
            "batch_cpu_seconds": cpu, "batch_members": len(chunk.runs)}
        Path(spec.run_dir).mkdir(parents=True, exist_ok=True)
        if chunk.mcap:
            res["mcap"] = write_mcap(m, spec, run, res)
        (Path(spec.run_dir) / "result.json").write_text(json.dumps(res, indent=1))
        out.append(res)
    return out


def write_mcap(m, spec: RunSpec, run, res: dict[str, Any]) -> str:
    """``run_dir/run.mcap``: the member's truth at ``spec.truth_hz``, its iteration records
    and an event per trial."""
    import numpy as np

    from gcs.links import LinkOptions
    from gcs.session import Session

    info = {"mission": m.name, "source": m.source, "seed": spec.seed, "speed": 1.0,
            "sweep_run": spec.index, "runner": "batch"}
    with Session(m.name, m.log_dir, spec.run_dir, LinkOptions(), info,
                 progress=lambda _: None) as s:
        s.record_provenance(m.source, [(m.vehicle, m.profile)], seed=spec.seed,
                            sweep=res | {"e_pos": None, "status": None})
        t, x = run.truth_t, run.truth_x
        step = max(1, round((1.0 / spec.truth_hz) / float(t[1] - t[0])))
        for k in range(0, len(t), step):
            s.flog.log_truth(m.vehicle, float(t[k]), x[k, 0:3], x[k, 6:10], x[k, 3:6],
                             x[k, 10:13])
        for rec in run.records:
            s.flog.log_iteration(rec)
            s.flog.event(rec.t, f"batch trial j = {rec.j}: e_pos {100 * rec.e_pos:.2f} cm",
                         name="mission")
        if run.status != "ok":
            s.flog.event(float(t[-1]), f"sweep run stopped: {run.status}", level="error")
        if not np.all(np.isfinite(x[-1, :3])):
            s.flog.event(float(t[-1]), "the member's state is not finite", level="error")
    return str(Path(spec.run_dir) / "run.mcap")


def run_batches(items: list[RunSpec], mission_file: str, trials: int, *,
                batch_size: int | None, workers: int | None, executor,
                mcap: bool = True, progress: Callable[[str], None] | None = None
                ) -> list[dict[str, Any]]:
    """Every run, in batches (one batch: in this process, with ``progress``)."""
    from learnfly.parallel import run_map

    cs = chunks(items, mission_file, trials, batch_size, mcap)
    if len(cs) == 1 and executor is None:
        return fly_chunk(cs[0], progress)
    return [r for rs in run_map(fly_chunk, cs, workers=workers, executor=executor) for r in rs]


__all__ = ["BatchChunk", "OMITS", "chunks", "fly_chunk", "run_batches", "write_mcap"]

"""The two-drone transfer mission (thesis §10.4, Algorithm 4, Tables 10.3-10.4), a mode of
the mission runner over any arena link.

1. **Source**: the source vehicle flies S-ILC trials (:meth:`gcs.runner.MissionRunner.
   learn_trials`, its own arena) until e_pos < ``e_pos_target`` or N_S trials; u_1^L is the
   update after the last trial (Algorithm 4) or the last flown table (``learnt: flown``).
2. **Maps**: M_nom (nominal target model) and M_unc (the uncertain family) from
   :func:`gcs.transfer.synthesize_map`, structure eqs. (10.14)-(10.15).
3. **Transfer**: U_{1,T} = p_0 + M (u_1^L - p_0) with zero initial state of M, p_0 the hover
   point the trial starts from (the lifted models are about that point; M(0) = 1).
4. **Target**: for each case (no transfer, U_1 = Y_d; nominal map; uncertain map) a fresh
   arena with the target vehicle (the same seed for every case) flies N_T trials with S-ILC.

Each phase opens its own arena through ``open_arena(phase, mission, seed, flog)`` (a context
manager yielding an :class:`gcs.runner.ArenaLink`: in-process or the three processes, see
:mod:`gcs.session`), so everything goes to one MCAP, the phases one after the other on the
log's time axis (each arena's sim time shifted, :class:`gcs.logwire.ShiftedLog`); the
iteration records carry the tags ``case``, ``vehicle``, ``controller`` (and ``map``).
:func:`gcs.transfer_review.review_transfer` rebuilds Tables 10.3/10.4 from the log.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import numpy as np

from gcs.learning import LiftedModel
from gcs.logwire import ShiftedLog
from gcs.mission import Mission
from gcs.runner import MissionRunner, RunResult, thesis_model
from gcs.transfer import (
    MapStructure,
    SynthesisOptions,
    TransferMap,
    coefficient_family,
    makeweight,
    synthesize_map,
    transfer_setpoints,
)
from gcs.transfer_mission import TransferMission
from gcs.transfer_review import (
    CASE_LABEL,
    THESIS_TABLE_10_3,
    THESIS_TABLE_10_4,
    fmt_coefficients,
    review_transfer,
)

OpenArena = Callable[[str, Mission, int, object], AbstractContextManager]


@dataclass
class TransferRun:
    mission: str
    source: RunResult
    maps: dict[str, TransferMap]
    map_seconds: dict[str, float]
    U1_L: np.ndarray
    U2: dict[str, np.ndarray]
    targets: dict[str, RunResult]

    def ratio(self, case: str) -> float:
        """First target trial e_pos of ``case`` over the no-transfer one."""
        return self.targets[case].e_pos[0] / self.targets["no_tl"].e_pos[0]


def synthesize_maps(tm: TransferMission, which=("nominal", "uncertain")
                    ) -> tuple[dict[str, TransferMap], dict[str, float]]:
    """M_nom and M_unc of the mission (eqs. 10.14 / 10.15 structure)."""
    ms = tm.maps
    W = makeweight(ms.dc_gain, ms.crossover, ms.hf_gain)
    st, opt = MapStructure(ms.n_num, ms.n_den), SynthesisOptions(tiebreak=ms.tiebreak)
    out, secs = {}, {}
    for kind in which:
        targets = [ms.G2] if kind == "nominal" else \
            coefficient_family(ms.G2, ms.rel_num, ms.rel_den, ms.samples, seed=ms.uncertainty_seed)
        t0 = time.perf_counter()
        out[kind] = synthesize_map(ms.G1, targets, W, st, nominal=ms.G2, options=opt)
        secs[kind] = time.perf_counter() - t0
    return out, secs


def transfer_table(M, U1_L: np.ndarray, p0: np.ndarray, t_ilc: float, hold: str) -> np.ndarray:
    """U_{1,T} = p_0 + M (u_1^L - p_0): M from zero state about the hover point p_0."""
    return p0 + transfer_setpoints(M, np.asarray(U1_L) - p0, t_ilc, hold)


class TransferRunner:
    """Flies a :class:`TransferMission`, one arena per phase from ``open_arena``."""

    GAP = 1.0  # s of log time between two phases

    def __init__(self, tm: TransferMission, open_arena: OpenArena, flightlog=None,
                 seed: int | None = None, progress: Callable[[str], None] = print):
        self.tm = tm
        self.open_arena = open_arena
        self.flog = flightlog
        self.seed = tm.seed if seed is None else seed
        self.progress = progress
        self._offset = 0.0

    def fly_phase(self, case: str, m: Mission, model: LiftedModel, U_first: np.ndarray,
                  n_trials: int, seed: int, stop_below: float | None = None,
                  final_update: bool = False, extra: dict | None = None) -> RunResult:
        """One phase of Algorithm 4 in a fresh arena: take off, the trial loop, land."""
        flog = None if self.flog is None else ShiftedLog(self.flog, self._offset)
        with self.open_arena(case, m, seed, flog) as link:
            runner = MissionRunner(m, link, progress=self.progress, flightlog=flog)
            runner.say(f"[{link.now():7.2f} s] === {CASE_LABEL[case]} on {m.vehicle} "
                       f"({m.controller}) ===")
            runner.take_off()
            runner.select_controller(m.controller)
            tags = {"case": case, "vehicle": m.vehicle, "controller": m.controller,
                    **(extra or {})}
            res = runner.learn_trials(U_first, model, n_trials, label=case,
                                      stop_below=stop_below, final_update=final_update,
                                      tags=tags)
            runner.land()
            self._offset += link.now() + self.GAP
        return res

    # ---- Algorithm 4 ------------------------------------------------------------------
    def run(self) -> TransferRun:
        tm = self.tm
        src_m, tgt_m = tm.source, tm.target
        t_ilc = src_m.learning.t_ilc
        N = int(round(src_m.trajectory.duration / t_ilc)) + 1
        model_s, model_t = thesis_model(src_m, N), thesis_model(tgt_m, N)
        Y_d = src_m.trajectory.position(model_s.input_times())[:, :2]
        p0 = src_m.trajectory.start[:2]
        source = self.fly_phase("source", src_m, model_s, Y_d, tm.N_S, self.seed,
                                stop_below=tm.e_pos_target,
                                final_update=tm.learnt == "next")
        U1_L = source.U_next if tm.learnt == "next" else source.trials[-1].U
        if source.e_pos[-1] >= tm.e_pos_target:
            self.progress(f"warning: the source did not reach e_pos < "
                          f"{100 * tm.e_pos_target:g} cm in {tm.N_S} trials "
                          f"({100 * source.e_pos[-1]:.2f} cm); transferring what it learnt")
        kinds = tuple(c for c in tm.cases if c != "no_tl")
        maps, secs = synthesize_maps(tm, kinds)
        U2 = {}
        for kind, M in maps.items():
            U2[kind] = transfer_table(M, U1_L, p0, t_ilc, tm.maps.hold)
            self.progress(f"map {kind}: num {fmt_coefficients(M.num)} / den "
                          f"{fmt_coefficients(M.den)}, ||W(G1 - G2 M)||_inf = {M.norm:.4f} "
                          f"over {M.n_samples} model(s), {secs[kind]:.2f} s")
        targets = {}
        for case in tm.cases:
            U_first = Y_d if case == "no_tl" else U2[case]
            extra = {} if case == "no_tl" else {
                "map": {"num": list(maps[case].num), "den": list(maps[case].den),
                        "norm": maps[case].norm, "n_models": maps[case].n_samples,
                        "synthesis_seconds": secs[case], "hold": tm.maps.hold}}
            targets[case] = self.fly_phase(case, tgt_m, model_t, U_first, tm.N_T,
                                           self.seed + 1, extra=extra)
        return TransferRun(tm.name, source, maps, secs, U1_L, U2, targets)


__all__ = ["THESIS_TABLE_10_3", "THESIS_TABLE_10_4", "TransferRun", "TransferRunner",
           "review_transfer", "synthesize_maps", "transfer_table"]

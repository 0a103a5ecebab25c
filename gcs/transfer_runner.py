"""The two-drone transfer mission (thesis §10.4, Algorithm 4, Tables 10.3-10.4), in-process.

1. **Source**: the source vehicle flies S-ILC trials (:class:`gcs.runner.MissionRunner`'s
   take-off, settle, trial and land phases, its own :class:`gcs.inprocess.InProcessArena`)
   until e_pos < ``e_pos_target`` or N_S trials; u_1^L is the update after the last trial
   (Algorithm 4) or the last flown table (``learnt: flown``).
2. **Maps**: M_nom (nominal target model) and M_unc (the uncertain family) from
   :func:`gcs.transfer.synthesize_map`, structure eqs. (10.14)-(10.15).
3. **Transfer**: U_{1,T} = p_0 + M (u_1^L - p_0) with zero initial state of M, p_0 the hover
   point the trial starts from (the lifted models are about that point; M(0) = 1).
4. **Target**: for each case (no transfer, U_1 = Y_d; nominal map; uncertain map) a fresh
   arena with the target vehicle (the same seed for every case) flies N_T trials with S-ILC.

Everything goes to one MCAP (phases one after the other on the log's time axis, each arena's
sim time shifted); the iteration records carry ``case``, ``vehicle`` and ``controller``
(``phase`` is the start/stop marker of :meth:`FlightLog.mark_iteration`).
:func:`review_transfer` rebuilds Tables 10.3/10.4, PNG plots and ``report.md`` from the log.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs.inprocess import InProcessArena
from gcs.learning import LiftedModel
from gcs.mission import Mission
from gcs.runner import (
    InProcessLink,
    MissionAbortedError,
    MissionRunner,
    Trial,
    learning_record,
    make_learner,
    thesis_model,
)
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
from learnfly import commands as cmds

THESIS_TABLE_10_3 = [0.7675, 0.0902, 0.0296]  # e_pos [m], source S-ILC, j = 0, 1, 2
THESIS_TABLE_10_4 = {"no_tl": 0.7244, "nominal": 0.0814, "uncertain": 0.0989}  # first trial
THESIS_MAPS = {"nominal": ((0.14, 1.79, 1.79, 1.0), (0.15, 1.66, 1.78, 1.0)),  # eq. (10.14)
               "uncertain": ((0.50, 1.34, 1.60, 1.0), (0.49, 1.35, 1.50, 1.0))}  # (10.15)
CASE_LABEL = {"source": "source S-ILC", "no_tl": "No TL", "nominal": "TL with M_nom(s)",
              "uncertain": "TL with M_unc(s)"}


class _ShiftedLog:
    """A :class:`FlightLog` seen from one arena: its sim time plus ``offset`` seconds, so the
    phases follow one another on the log's time axis."""

    def __init__(self, flog, offset: float):
        self.flog, self.offset = flog, offset

    def event(self, t, text, **kw):
        return self.flog.event(t + self.offset, text, **kw)

    def mark_iteration(self, t, j, phase, **data):
        return self.flog.mark_iteration(t + self.offset, j, phase, **data)

    def log_truth(self, veh, t, *a, **kw):
        return self.flog.log_truth(veh, t + self.offset, *a, **kw)

    def log_mocap(self, body, t, *a, **kw):
        return self.flog.log_mocap(body, t + self.offset, *a, **kw)

    def log_setpoint(self, veh, rec):
        return self.flog.log_setpoint(veh, dataclasses.replace(rec, t=rec.t + self.offset))


@dataclass
class PhaseResult:
    case: str  # source | no_tl | nominal | uncertain
    vehicle: str
    controller: str
    trials: list[Trial] = field(default_factory=list)
    U_next: np.ndarray | None = None

    @property
    def e_pos(self) -> list[float]:
        return [t.e_pos for t in self.trials]


@dataclass
class TransferRun:
    mission: str
    source: PhaseResult
    maps: dict[str, TransferMap]
    map_seconds: dict[str, float]
    U1_L: np.ndarray
    U2: dict[str, np.ndarray]
    targets: dict[str, PhaseResult]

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
    """Flies a :class:`TransferMission` in-process; see the module doc."""

    GAP = 1.0  # s of log time between two phases

    def __init__(self, tm: TransferMission, flightlog=None, seed: int | None = None,
                 progress: Callable[[str], None] = print, log_truth_hz: float = 50.0):
        self.tm = tm
        self.flog = flightlog
        self.seed = tm.seed if seed is None else seed
        self.progress = progress
        self.log_truth_hz = log_truth_hz
        self._offset = 0.0

    # ---- one vehicle, one phase -------------------------------------------------------
    def _arena(self, m: Mission, seed: int, flog) -> InProcessArena:
        arena = InProcessArena(m.vehicle, m.arena, seed=seed, profile=m.profile)
        if flog is not None:
            veh = m.vehicle

            def record(sim, t: float) -> None:
                tr = sim.truth
                flog.log_truth(veh, t, tr.position, tr.quaternion, tr.velocity, tr.rates)

            n_frames = [0]

            def record_mocap(sim, t: float) -> None:
                for f in arena.frames[n_frames[0]:]:
                    flog.log_mocap(f.body, f.capture_time, f.position, f.quaternion,
                                   f.tracking_valid)
                n_frames[0] = len(arena.frames)

            arena.sim.add_task(1.0 / self.log_truth_hz, record, "log-truth")
            arena.sim.add_task(0.05, record_mocap, "log-mocap")
        arena.run(1.0)
        return arena

    def _set_controller(self, runner: MissionRunner, arena: InProcessArena, name: str) -> None:
        """Select the FCC's position controller; refuse rather than fly stock PX4 silently."""
        if name == "px4":
            return
        try:
            runner.link.command(cmds.SelectController(name=name))
        except Exception as exc:  # noqa: BLE001 - the FCC's refusal, whatever its type
            raise MissionAbortedError(f"the FCC refused controller {name!r}: {exc}") from exc
        got = getattr(getattr(arena.fcc, "controller", None), "name", None)
        if got != name:
            raise MissionAbortedError(f"the FCC does not support controller {name!r} (it "
                                      f"flies {got or 'px4'}): use controller: px4")
        runner.say(f"[{runner.link.now():7.2f} s] position controller: {name}")

    def fly_phase(self, case: str, m: Mission, model: LiftedModel, U_first: np.ndarray,
                  n_trials: int, seed: int, stop_below: float | None = None,
                  final_update: bool = False, extra: dict | None = None) -> PhaseResult:
        flog = None if self.flog is None else _ShiftedLog(self.flog, self._offset)
        arena = self._arena(m, seed, flog)
        link = InProcessLink(arena)
        runner = MissionRunner(m, link, progress=self.progress, flightlog=flog)
        learner = make_learner(m, model)
        res = PhaseResult(case, m.vehicle, m.controller)
        runner.say(f"[{link.now():7.2f} s] === {CASE_LABEL[case]} on {m.vehicle} "
                   f"({m.controller}) ===")
        runner.take_off()
        self._set_controller(runner, arena, m.controller)
        U = np.asarray(U_first, float)
        runner._check_table(U)
        tags = {"case": case, "vehicle": m.vehicle, "controller": m.controller, **(extra or {})}
        for j in range(n_trials):
            runner.settle_at(m.trajectory.start)
            if flog is not None:
                flog.mark_iteration(link.now(), j, "start", **tags)
            trial = runner.fly_trial(j, U, model)
            res.trials.append(trial)
            runner.say(f"[{link.now():7.2f} s] {case} j = {j}: e_pos = "
                       f"{100 * trial.e_pos:.2f} cm")
            done = stop_below is not None and trial.e_pos < stop_below
            last = j + 1 >= n_trials or done
            if not last or final_update:
                w0 = time.perf_counter()
                U = np.asarray(learner.update(trial.U, trial.Y, trial.Y_d).U_next)
                trial.update_seconds = time.perf_counter() - w0
                runner._check_table(U)
            if flog is not None:
                rec = learning_record(m, model, trial, U)
                rec["last"] = bool(last)
                flog.mark_iteration(link.now(), j, "stop", **rec, **tags)
            if done:
                runner.say(f"          e_pos < {100 * stop_below:g} cm: source learnt")
                break
        res.U_next = U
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
            self.progress(f"map {kind}: num {_fmt(M.num)} / den {_fmt(M.den)}, "
                          f"||W(G1 - G2 M)||_inf = {M.norm:.4f} over {M.n_samples} model(s), "
                          f"{secs[kind]:.2f} s")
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


def _fmt(c) -> str:
    return "[" + " ".join(f"{x:.3g}" for x in c) + "]"


# ---- review (from the log) --------------------------------------------------------------
def _records(path: Path) -> dict[str, list[dict]]:
    from gcs.flightlog import read_iterations

    out: dict[str, list[dict]] = {}
    for r in read_iterations(path):
        if r.get("phase") == "stop" and "case" in r and "U_j" in r:
            out.setdefault(r["case"], []).append(r)
    for recs in out.values():
        recs.sort(key=lambda r: r["j"])
    if "source" not in out:
        raise ValueError(f"{path}: no transfer-mission iteration records")
    return out


def format_tables(recs: dict[str, list[dict]]) -> str:
    src = recs["source"]
    e = [r["e_pos"] for r in src]
    lines = [f"Table 10.3 - S-ILC on the source ({src[0]['vehicle']}, {src[0]['controller']})",
             "  j   e_pos [m]  e_j/e_0 [%]  |e_j-e_j-1|/e_j-1 [%]  thesis e_pos [m]  thesis [%]"]
    for i, ej in enumerate(e):
        ch = "-" if i == 0 else f"{100 * abs(ej - e[i - 1]) / e[i - 1]:.2f}"
        th = THESIS_TABLE_10_3[i] if i < len(THESIS_TABLE_10_3) else None
        ths = "-" if th is None else f"{th:.4f}"
        thr = "-" if th is None else f"{100 * th / THESIS_TABLE_10_3[0]:.2f}"
        lines.append(f"  {i:<3d} {ej:9.4f}  {100 * ej / e[0]:11.2f}  {ch:>21s}  {ths:>16s}  "
                     f"{thr:>10s}")
    cases = [c for c in ("no_tl", "nominal", "uncertain") if c in recs]
    base = recs["no_tl"][0]["e_pos"] if "no_tl" in recs else math.nan
    veh = recs[cases[0]][0]["vehicle"] if cases else "?"
    lines += ["", f"Table 10.4 - first trial on the target ({veh}, "
                  f"{recs[cases[0]][0]['controller'] if cases else '?'})",
              "  case                e_pos [m]  e/e_NoTL [%]  thesis e_pos [m]  thesis [%]"
              "  | e_pos per trial j = 0.. [m]"]
    for c in cases:
        ec = [r["e_pos"] for r in recs[c]]
        th = THESIS_TABLE_10_4[c]
        lines.append(f"  {CASE_LABEL[c]:18s} {ec[0]:9.4f}  {100 * ec[0] / base:12.1f}  "
                     f"{th:16.4f}  {100 * th / THESIS_TABLE_10_4['no_tl']:10.1f}  | "
                     + " ".join(f"{x:.4f}" for x in ec))
    for c in cases:
        mp = recs[c][0].get("map")
        if mp:
            lines.append(f"  M_{c[:3]}: num {_fmt(mp['num'])} / den {_fmt(mp['den'])}, "
                         f"||W(G1 - G2 M)||_inf = {mp['norm']:.4f} ({mp['n_models']} models); "
                         f"thesis {_fmt(THESIS_MAPS[c][0])} / {_fmt(THESIS_MAPS[c][1])}")
    return "\n".join(lines)


def _plots(recs: dict[str, list[dict]], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    cases = [c for c in ("no_tl", "nominal", "uncertain") if c in recs]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy([r["j"] for r in recs["source"]], [r["e_pos"] for r in recs["source"]], "o-",
                label="source (this run)")
    ax.semilogy(range(3), THESIS_TABLE_10_3, "s--", label="source, thesis Table 10.3")
    for c in cases:
        ax.semilogy([r["j"] for r in recs[c]], [r["e_pos"] for r in recs[c]], "o-",
                    label=f"target: {CASE_LABEL[c]}")
    ax.set_xlabel("iteration j")
    ax.set_ylabel("e_pos [m]")
    ax.legend(fontsize=8)
    paths.append(out / "transfer_e_pos.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    Y_d = np.asarray(recs["source"][0]["Y_d"])
    t = (recs["source"][0]["shift"] + np.arange(len(Y_d))) * recs["source"][0]["t_ilc"]
    for axis, name in ((0, "north"), (1, "east")):  # thesis Figs. 10.10 / 10.11
        fig, ax = plt.subplots(figsize=(9, 4))
        ax.plot(t, Y_d[:, axis], "k--", lw=2, label="reference")
        for c in cases:
            ax.plot(t, np.asarray(recs[c][0]["Y_j"])[:, axis], label=CASE_LABEL[c])
        ax.set_xlabel("time from the trial start [s]")
        ax.set_ylabel(f"{name.capitalize()} [m]")
        ax.set_title(f"Target, first trial: {name} position with and without TL")
        ax.legend(fontsize=8)
        paths.append(out / f"transfer_{name}.png")
        fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 7))  # thesis Fig. 10.12
    ax.plot(Y_d[:, 1], Y_d[:, 0], "k--", lw=2, label="reference")
    for c in cases:
        Y = np.asarray(recs[c][0]["Y_j"])
        ax.plot(Y[:, 1], Y[:, 0], label=f"{CASE_LABEL[c]} ({100 * recs[c][0]['e_pos']:.1f} cm)")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal")
    ax.set_title("Target, first trial: eight-shape with and without TL")
    ax.legend(fontsize=8)
    paths.append(out / "transfer_xy.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return paths


def review_transfer(path: str | Path, out_dir: str | Path | None = None
                    ) -> tuple[str, Path]:
    """Tables 10.3/10.4 (with the thesis values), plots and ``report.md`` from the log."""
    path = Path(path)
    out = Path(out_dir) if out_dir else path.parent
    out.mkdir(parents=True, exist_ok=True)
    recs = _records(path)
    text = format_tables(recs)
    pngs = _plots(recs, out)
    name = recs["source"][0]["mission"].split("/")[0]
    lines = [f"# Transfer mission `{name}` (thesis §10.4, Algorithm 4)", "",
             f"Log: `{path.name}`; t_ILC = {recs['source'][0]['t_ilc']} s; in-process arena "
             "(sim time).", "", "```", text, "```", ""]
    lines += [f"![{p.stem}]({p.name})" for p in pngs]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return text, report


__all__ = ["PhaseResult", "THESIS_TABLE_10_3", "THESIS_TABLE_10_4", "TransferRun",
           "TransferRunner", "review_transfer", "synthesize_maps", "transfer_table"]

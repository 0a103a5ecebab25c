"""``gcs review RUN.mcap``: the per-trial table (thesis Table 9.4's columns), the validity of
every trial, figures and a one-page ``report.md``, from the log alone.

Per trial j: e_pos (eq. 9.11), e_pos,j / e_pos,0, the change from the previous trial, the
update time, and whether the trial was a valid sample of the experiment
(:func:`gcs.trial_health.assess` redone on the logged set-point, mocap and status streams:
the largest set-point and mocap gaps, airborne in OFFBOARD throughout, on the mission's
controller), and how often it was flown again. The thesis' values (Table 9.4) are shown
only when the run is the thesis' own mission (:func:`thesis_setup`: ANT-X in its base
profile, PX4 position control, the eight of eq. (9.13), S-ILC or K-ILC at t_ILC = 0.05 s
with Table 9.1's weights and the model of eq. (9.12)); any other mission is reviewed on
its own. Figures: :mod:`gcs.review_plots` (PNG and SVG, the run id, vehicle and seed on
each).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gcs.flightlog import LogError, read_log
from gcs.flightlog import schemas as sch
from gcs.learn import load_trials
from gcs.learning import relative_indicators
from gcs.trial_health import TrialHealth, assess
from learnfly.records import IterationRecord

THESIS_TABLE_9_4 = {  # e_pos [m] per iteration, thesis Table 9.4
    "s-ilc": [0.422, 0.040, 0.018],
    "k-ilc": [0.422, 0.072, 0.050, 0.044],
}
# the thesis' §9.4 set-up (missions/eight_antx_silc.yaml, eight_antx_kilc.yaml)
THESIS_SETUP: dict[str, Any] = {
    "vehicle": "antx", "profile": "base", "controller": "px4",
    "trajectory": {"type": "eight", "laps": 1, "ramp": 2.0, "time_scale": 1.0,
                   "altitude": 2.0},
    "learning": {"t_ilc": 0.05, "weights": {"W_e": 1.0, "W_du": 0.01, "W_u": 0.0},
                 "smoother": {"P0": 0.1, "R": 0.01, "Q": 0.1},
                 "model": {"source": "thesis"}},
}


@dataclass
class RunContext:
    """What the log says about the run beside the trials."""

    run_id: str
    vehicle: str = "?"
    profile: str = "?"
    controller: str = "?"
    seed: str = "?"
    mode: str = "?"
    revision: str = "?"
    thesis: bool = False
    thesis_note: str = "no /provenance record: not compared with the thesis"
    health: dict[int, TrialHealth | None] = field(default_factory=dict)
    repeats: dict[int, int] = field(default_factory=dict)

    def stamp(self, algorithm: str) -> str:
        return (f"run {self.run_id} | vehicle {self.vehicle} ({self.profile}) | "
                f"{self.controller} + {algorithm} | seed {self.seed}")


def _same(want: Any, got: Any) -> bool:
    if isinstance(want, dict):
        return isinstance(got, dict) and all(_same(v, got.get(k)) for k, v in want.items())
    if isinstance(want, float):
        try:
            return math.isclose(float(got), want, rel_tol=1e-9, abs_tol=1e-12)
        except (TypeError, ValueError):
            return False
    return want == got


def thesis_setup(mission: dict, profile: str, algorithm: str) -> tuple[bool, str]:
    """Is this mission (its YAML as flown) the thesis' own §9.4 experiment? And why not."""
    if algorithm not in THESIS_TABLE_9_4:
        return False, (f"learner {algorithm} is not one of the thesis' "
                       f"({', '.join(THESIS_TABLE_9_4)})")
    got = {**mission, "profile": profile, "controller": mission.get("controller", "px4")}
    for key, want in THESIS_SETUP.items():
        if not _same(want, got.get(key)):
            return False, f"{key} differs from the thesis' ({want})"
    return True, "the thesis' own mission (§9.4): its Table 9.4 values are shown"


def _health(log, veh: str, body: str, controller: str, r: IterationRecord
            ) -> TrialHealth | None:
    """The trial's validity redone from the logged streams (None: none logged)."""
    sp, mc, st = (log.topics.get(t) for t in (sch.setpoint_topic(veh), sch.mocap_topic(body),
                                              sch.status_topic(veh)))
    if sp is None and mc is None and st is None or math.isnan(r.t_start):
        return None
    t0 = r.t_start
    t1 = t0 + (len(r.U_j) - 1) * r.t_ilc  # the table's last sample (gcs.runner.fly_trial)
    sp_t = None if sp is None else [m["t"] for m in sp.messages]
    mc_t = None if mc is None else [m["timestamp"] / 1e9 for m in mc.messages]
    modes = None if st is None else [(m["t"], m.get("fcu_mode"), bool(m.get("in_air")))
                                     for m in st.messages]
    h = assess(t0, t1, r.t_ilc, sp_t, mc_t, modes)
    if st is not None and controller != "?":
        other = {m.get("controller") for m in st.messages if t0 <= m["t"] <= t1} - {controller}
        other.discard(None)
        if other:
            why = f"flown on {', '.join(sorted(other))}, not {controller}"
            h = TrialHealth(h.setpoint_gap, h.mocap_gap, h.offboard, h.limit,
                            (*h.reasons, why))
    return h


class _Wanted:
    """The topics the review decodes (one pass over the file): provenance, iterations and
    every vehicle's set-points, status and mocap poses (``read_log`` asks ``in``)."""

    def __contains__(self, topic: object) -> bool:
        t = str(topic)
        return t in (sch.PROVENANCE_TOPIC, sch.ITERATION_TOPIC) or \
            t.startswith("/fcc/") and t.endswith(("/setpoint", "/status")) or \
            t.startswith("/mocap/") and t.endswith("/pose")


def run_context(path: Path, records: list[IterationRecord]) -> RunContext:
    """Run id, vehicle, seed, thesis check and per-trial validity, from the log."""
    ctx = RunContext(run_id=path.parent.name or path.stem)
    meta = read_log(path, topics=_Wanted())  # type: ignore[arg-type]
    run = meta.metadata.get("run", {})
    ctx.seed, ctx.mode = run.get("seed", "?"), run.get("mode", "?")
    starts = Counter(m["j"] for m in meta.iterations() if m.get("phase") == "start")
    ctx.repeats = {r.j: max(starts.get(r.j, 1) - 1, 0) for r in records}
    ctx.vehicle = run.get("vehicle", "?")
    prov = meta.topics.get(sch.PROVENANCE_TOPIC)
    mission: dict = {}
    if prov is not None and prov.messages:
        mission = _from_provenance(ctx, prov.messages[0], records[0].algorithm)
    if ctx.vehicle != "?":
        body = _body(mission, ctx.vehicle)
        ctx.health = {r.j: _health(meta, ctx.vehicle, body, ctx.controller, r)
                      for r in records}
    return ctx


def _from_provenance(ctx: RunContext, p: dict, algorithm: str) -> dict:
    """Fill ``ctx`` from the ``/provenance`` record; the mission as flown (a dict)."""
    ctx.revision = (p.get("git_revision") or "?")[:10] + ("+dirty" if p.get("git_dirty") else "")
    try:
        mission = yaml.safe_load(p.get("mission_text") or "") or {}
    except yaml.YAMLError:
        mission = {}
    vehicles = p.get("vehicles") or {}
    ctx.vehicle = str(mission.get("vehicle") or next(iter(vehicles), ctx.vehicle))
    ctx.profile = str((vehicles.get(ctx.vehicle) or {}).get("profile", "?"))
    ctx.controller = str(mission.get("controller", "px4"))
    ctx.seed = str(p.get("run", {}).get("seed", ctx.seed))
    ctx.thesis, ctx.thesis_note = thesis_setup(mission, ctx.profile, algorithm)
    return mission


def _body(mission: dict, vehicle: str) -> str:
    from gcs.arena import load_arena

    try:
        arena = load_arena(str(mission.get("arena", "flyart")))
    except (OSError, ValueError):
        return vehicle
    return next((b for b, v in arena.bodies.items() if v == vehicle), vehicle)


def table(records: list[IterationRecord]) -> list[dict]:
    """Table 9.4 rows: j, e_pos (m), e_j / e_0 and |e_j - e_j-1| / e_j-1 (%), update (s)."""
    e = np.array([r.e_pos for r in records])
    ind = relative_indicators(e)
    return [{"j": r.j, "e_pos": float(ind["e_pos"][i]),
             "rel_to_first": float(ind["rel_to_first"][i]),
             "rel_change": float(ind["rel_change"][i]),
             "update_seconds": r.update_seconds} for i, r in enumerate(records)]


def _valid(h: TrialHealth | None) -> str:
    return "n/a" if h is None else "yes" if h.valid else "NO"


def format_table(rows: list[dict], algorithm: str, ctx: RunContext | None = None) -> str:
    """The rows as text; the thesis' Table 9.4 column only for the thesis' own mission."""
    thesis = THESIS_TABLE_9_4.get(algorithm, []) if ctx is not None and ctx.thesis else None
    head = "  j   e_pos [m]  e_j/e_0 [%]  |e_j-e_j-1|/e_j-1 [%]  update [ms]  valid"
    lines = [f"Learning performance ({algorithm}), thesis Table 9.4 format",
             head + ("  thesis e_pos [m]" if thesis is not None else "")]
    for row in rows:
        change = "-" if np.isnan(row["rel_change"]) else f"{row['rel_change']:.2f}"
        u = row["update_seconds"]
        upd = "-" if u is None or math.isnan(u) else f"{1000 * u:.1f}"
        ok = _valid(ctx.health.get(row["j"])) if ctx is not None else "n/a"
        line = (f"  {row['j']:<3d} {row['e_pos']:9.4f}  {row['rel_to_first']:11.2f}  "
                f"{change:>21s}  {upd:>11s}  {ok:>5s}")
        if thesis is not None:
            th = f"{thesis[row['j']]:.3f}" if row["j"] < len(thesis) else "-"
            line += f"  {th:>16s}"
        lines.append(line)
    return "\n".join(lines)


def _ms(v: float) -> str:
    return "-" if v is None or math.isnan(v) else f"{1000 * v:.0f}"


def report_markdown(records: list[IterationRecord], rows: list[dict], ctx: RunContext,
                    pngs: list[Path], log_name: str, truncated: str | None) -> str:
    """The one-page report (GitHub Markdown)."""
    r0 = records[0]
    name = r0.mission or ctx.run_id
    thesis = THESIS_TABLE_9_4.get(r0.algorithm, []) if ctx.thesis else None
    e0, en = rows[0]["e_pos"], rows[-1]["e_pos"]
    n_bad = sum(1 for h in ctx.health.values() if h is not None and not h.valid)
    verdict = ("validity not observable from this log" if not any(ctx.health.values()) else
               "all trials valid" if n_bad == 0 else f"**{n_bad} trial(s) invalid**")
    out = [f"# {name}: {r0.algorithm} on {ctx.vehicle}, {len(records)} trials", "",
           "| run | vehicle | controller | learner | seed | t_ILC | link | revision |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |",
           f"| `{ctx.run_id}` | {ctx.vehicle} ({ctx.profile}) | {ctx.controller} | "
           f"{r0.algorithm} | {ctx.seed} | {r0.t_ilc:g} s | {ctx.mode} | `{ctx.revision}` |", "",
           f"**e_pos** (eq. 9.11) {100 * e0:.2f} cm at j = {rows[0]['j']} → "
           f"{100 * en:.2f} cm at j = {rows[-1]['j']} ({rows[-1]['rel_to_first']:.1f} % of "
           f"the first); {verdict}.", ""]
    if truncated:
        out += [f"> **Warning:** {truncated}; the {len(records)} complete trial(s) are reviewed.",
                ""]
    head = ("| j | e_pos [cm] | e_j/e_0 [%] | change [%] | update [ms] | valid | set-point gap "
            "[ms] | mocap gap [ms] | repeats |")
    rule = "| ---: | ---: | ---: | ---: | ---: | :---: | ---: | ---: | ---: |"
    if thesis is not None:
        head += " thesis e_pos [cm] |"
        rule += " ---: |"
    out += [head, rule]
    for row in rows:
        h = ctx.health.get(row["j"])
        change = "-" if np.isnan(row["rel_change"]) else f"{row['rel_change']:.1f}"
        u = row["update_seconds"]
        line = (f"| {row['j']} | {100 * row['e_pos']:.2f} | {row['rel_to_first']:.1f} | "
                f"{change} | {'-' if u is None or math.isnan(u) else f'{1000 * u:.1f}'} | "
                f"{_valid(h)} | {_ms(h.setpoint_gap) if h else '-'} | "
                f"{_ms(h.mocap_gap) if h else '-'} | {ctx.repeats.get(row['j'], 0)} |")
        if thesis is not None:
            line += f" {100 * thesis[row['j']]:.1f} |" if row["j"] < len(thesis) else " - |"
        out.append(line)
    limit = next((h.limit for h in ctx.health.values() if h is not None), 2 * r0.t_ilc)
    out += ["", f"Valid: largest set-point and mocap gaps ≤ {_ms(limit)} ms (2 t_ILC), airborne "
            "in OFFBOARD throughout, on the mission's controller (`gcs/trial_health.py`, redone "
            "from the log). Repeats: times the trial was flown again after an invalid try.", ""]
    bad = [f"- j = {j}: {'; '.join(h.reasons)}" for j, h in ctx.health.items()
           if h is not None and not h.valid]
    out += [*bad, ""] if bad else []
    out += [f"Thesis comparison: {ctx.thesis_note}.", ""]
    fig = {p.stem: p.name for p in pngs}
    pairs = [("xy", "e_pos"), ("north", "east"), ("error",)]
    for pair in pairs:
        out.append(" ".join(f"![{s}]({fig[s]})" for s in pair if s in fig))
        out.append("")
    out += ["Vector versions: " + " · ".join(f"[{p.stem}.svg]({p.stem}.svg)" for p in pngs)
            + f". Log: `{log_name}`.", ""]
    return "\n".join(out)


def review(path: str | Path, out_dir: str | Path | None = None) -> tuple[str, Path]:
    """Print-ready table and the path of the written report."""
    from gcs import review_plots

    path = Path(path)
    records, truncated = load_trials(path)
    shape = records[0].Y_d.shape
    for r in records:
        if r.Y_d.shape != shape or r.t_ilc != records[0].t_ilc:
            raise LogError(f"{path}: /iteration record of trial j = {r.j}: Y_d {r.Y_d.shape} "
                           f"at t_ilc = {r.t_ilc:g} s, trial j = {records[0].j} has {shape} at "
                           f"{records[0].t_ilc:g} s (one reference per run)")
    first = records[0]
    out = Path(out_dir) if out_dir else path.parent
    ctx = run_context(path, records)
    rows = table(records)
    text = format_table(rows, first.algorithm, ctx)
    if truncated:
        text = f"warning: {truncated}; reviewing the {len(records)} complete trial(s)\n{text}"
    thesis = THESIS_TABLE_9_4.get(first.algorithm) if ctx.thesis else None
    pngs = review_plots.all_figures(records, out, ctx.stamp(first.algorithm), thesis)
    report = out / "report.md"
    report.write_text(report_markdown(records, rows, ctx, pngs, path.name, truncated) + "\n")
    return text, report


__all__ = ["THESIS_SETUP", "THESIS_TABLE_9_4", "RunContext", "format_table", "report_markdown",
           "review", "run_context", "table", "thesis_setup"]

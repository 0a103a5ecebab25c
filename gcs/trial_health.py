"""Trial health (issue 14, items 3-4): is a flown trial a valid sample of the experiment?

In free-running mode a loaded host can starve a process: the FCC's set-point stream or the
mocap stream then has a hole (0.47 s was seen at ``--speed 4``) and the trial's e_pos is a
number about the host, not about the controller. Learning from it (thesis Algorithm 3
takes Y_j as the response to U_j, eq. 9.8) would be wrong silently. :func:`assess` judges
one trial on what the GCS saw, in sim time:

* ``setpoint_gap``: the largest interval without a set-point from the FCC over the table,
  its edges included; invalid above ``2 t_ILC`` (the table is sampled at ``t_ILC``);
* ``mocap_gap``: the largest interval between mocap frames over the table; invalid above
  ``2 t_ILC`` (the output Y_j is interpolated from them, eq. 9.11);
* ``offboard``: the vehicle was airborne in OFFBOARD at every status sample over the
  table (the learnt set-points only act in OFFBOARD); invalid if not;
* ``slips``: how often fcu-sim's real-time pacing gave up during the table (its telemetry
  counts them): invalid if any (sim time then ran slower than the other processes');
* ``fusion_p99``: the largest p99 of the mocap capture -> fusion latency fcu-sim reported
  over the table: invalid above :data:`FUSION_LIMIT` (the FCU then fuses stale poses the
  learning model knows nothing of).

A quantity the link cannot observe is NaN / None and does not invalidate the trial.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

GAP_FACTOR = 2.0  # a gap longer than GAP_FACTOR x t_ILC invalidates the trial
FUSION_LIMIT = 0.05  # s: p99 capture -> fusion latency (camera 5 ms; lockstep 10-14 ms)


@dataclass(frozen=True)
class TrialHealth:
    """What :func:`assess` found; ``valid`` is True when ``reasons`` is empty."""

    setpoint_gap: float  # s of sim time (NaN: not observed)
    mocap_gap: float  # s of sim time
    offboard: bool | None  # airborne in OFFBOARD for the whole table (None: not observed)
    limit: float  # s: the gap threshold, GAP_FACTOR x t_ILC
    reasons: tuple[str, ...] = ()
    slips: int | None = None  # fcu-sim pacing slips during the table (None: not observed)
    fusion_p99: float = math.nan  # s, the largest p99 fusion latency reported (NaN: none)

    @property
    def valid(self) -> bool:
        return not self.reasons

    def summary(self) -> str:
        """One line for the console and the log's events."""
        def ms(v: float) -> str:
            return "n/a" if math.isnan(v) else f"{1000 * v:.0f} ms"
        verdict = "valid" if self.valid else "INVALID (" + "; ".join(self.reasons) + ")"
        off = "n/a" if self.offboard is None else "yes" if self.offboard else "no"
        pacing = "" if self.slips is None else \
            f", pacing slips {self.slips}, p99 fusion latency {ms(self.fusion_p99)}"
        return (f"{verdict}: largest set-point gap {ms(self.setpoint_gap)}, largest mocap "
                f"gap {ms(self.mocap_gap)} (limit {ms(self.limit)}), airborne in OFFBOARD "
                f"throughout: {off}{pacing}")

    def to_dict(self) -> dict:
        return {"valid": self.valid, "setpoint_gap": self.setpoint_gap,
                "mocap_gap": self.mocap_gap, "offboard": self.offboard,
                "limit": self.limit, "reasons": list(self.reasons), "slips": self.slips,
                "fusion_p99": self.fusion_p99}


def largest_gap(times: Iterable[float], t0: float, t1: float) -> float:
    """The largest interval of ``[t0, t1]`` without a sample of ``times`` (edges count;
    ``t1 - t0`` when there is none)."""
    t = np.sort(np.array([x for x in times if t0 <= x <= t1], float))
    edges = np.concatenate([[t0], t, [t1]])
    return float(np.max(np.diff(edges)))


def assess(t0: float, t1: float, t_ilc: float, setpoint_times: Sequence[float] | None,
           mocap_times: Sequence[float] | None,
           modes: Sequence[tuple[float, str, bool]] | None,
           pacing: Sequence[tuple[float, int, float | None]] | None = None) -> TrialHealth:
    """Judge the table flown over ``[t0, t1]`` (sim s): set-point times and mocap capture
    times the GCS saw, ``(t, nav_state, in_air)`` status samples and ``(t, pacing slips,
    fusion latency p99)`` telemetry samples (None: not observed by this link)."""
    if not (t1 > t0 and t_ilc > 0):
        raise ValueError(f"assess: need t1 > t0 and t_ilc > 0, got t0 = {t0}, t1 = {t1}, "
                         f"t_ilc = {t_ilc}")
    limit = GAP_FACTOR * t_ilc
    sp = math.nan if setpoint_times is None else largest_gap(setpoint_times, t0, t1)
    mc = math.nan if mocap_times is None else largest_gap(mocap_times, t0, t1)
    off = None
    if modes is not None:
        inside = [(m, air) for t, m, air in modes if t0 <= t <= t1]
        off = bool(inside) and all(m == "OFFBOARD" and air for m, air in inside)
    reasons = []
    if sp > limit:
        reasons.append(f"set-point gap {1000 * sp:.0f} ms > {1000 * limit:.0f} ms")
    if mc > limit:
        reasons.append(f"mocap gap {1000 * mc:.0f} ms > {1000 * limit:.0f} ms")
    if off is False:
        reasons.append("not airborne in OFFBOARD for the whole table")
    slips, fusion = None, math.nan
    inside = [(n, p) for t, n, p in pacing or () if t0 <= t <= t1]
    if inside:
        slips = max(n for n, _ in inside) - min(n for n, _ in inside)
        lat = [p for _, p in inside if p is not None]
        fusion = max(lat) if lat else math.nan
        if slips:
            reasons.append(f"fcu-sim's pacing slipped {slips} times (the host could not keep "
                           "--speed)")
        if fusion > FUSION_LIMIT:
            reasons.append(f"p99 fusion latency {1000 * fusion:.0f} ms > "
                           f"{1000 * FUSION_LIMIT:.0f} ms")
    return TrialHealth(sp, mc, off, limit, tuple(reasons), slips, fusion)


__all__ = ["FUSION_LIMIT", "GAP_FACTOR", "TrialHealth", "assess", "largest_gap"]

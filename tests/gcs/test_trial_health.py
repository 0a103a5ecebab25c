"""Trial health (issue 14, items 3-4): a trial with a hole in the set-point or mocap
stream, or flown outside OFFBOARD, is invalid; the runner never learns from it, flies it
again, and stops (``InvalidTrialError``, ``gcs fly`` exit 3) when it stays invalid."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from gcs.links import InProcessLink
from gcs.mission import load_mission
from gcs.runner import InvalidTrialError, MissionRunner
from gcs.trial_health import assess, largest_gap


def test_gaps_and_modes_decide_validity():
    sp = np.arange(0.0, 6.01, 0.05)
    mc = np.arange(0.0, 6.01, 0.01)
    air = [(t, "OFFBOARD", True) for t in np.arange(0.0, 6.01, 0.05)]
    ok = assess(0.0, 6.0, 0.05, sp, mc, air)
    assert ok.valid and ok.setpoint_gap == pytest.approx(0.05) and ok.offboard
    assert ok.mocap_gap == pytest.approx(0.01)
    hole = sp[(sp < 2.0) | (sp > 2.47)]  # the 0.47 s hole seen at --speed 4
    bad = assess(0.0, 6.0, 0.05, hole, mc, air)
    assert not bad.valid and bad.setpoint_gap == pytest.approx(0.55)
    assert "set-point gap 550 ms > 100 ms" in bad.summary()
    # a set-point stream that stops before the end of the table: the edge counts
    assert largest_gap(sp[sp < 5.0], 0.0, 6.0) == pytest.approx(6.0 - 4.95)
    landed = air[:60] + [(t, "AUTO_LAND", True) for t, _, _ in air[60:]]
    assert assess(0.0, 6.0, 0.05, sp, mc, landed).reasons == \
        ("not airborne in OFFBOARD for the whole table",)
    blind = assess(0.0, 6.0, 0.05, None, None, None)  # a link that cannot tell
    assert blind.valid and math.isnan(blind.setpoint_gap) and blind.offboard is None


def test_pacing_slips_and_fusion_latency_decide_validity():
    sp = np.arange(0.0, 6.01, 0.05)
    mc = np.arange(0.0, 6.01, 0.01)
    air = [(t, "OFFBOARD", True) for t in np.arange(0.0, 6.01, 0.05)]
    calm = [(t, 3, 0.012) for t in np.arange(0.0, 6.01, 0.02)]  # 3 slips before the table
    ok = assess(0.0, 6.0, 0.05, sp, mc, air, calm)
    assert ok.valid and ok.slips == 0 and ok.fusion_p99 == pytest.approx(0.012)
    assert "pacing slips 0, p99 fusion latency 12 ms" in ok.summary()
    slipped = [(t, 3 if t < 3.0 else 4, 0.012) for t, _, _ in calm]
    assert assess(0.0, 6.0, 0.05, sp, mc, air, slipped).reasons == \
        ("fcu-sim's pacing slipped 1 times (the host could not keep --speed)",)
    late = [(t, 3, 0.08 if 2.0 < t < 2.5 else 0.012) for t, _, _ in calm]
    assert assess(0.0, 6.0, 0.05, sp, mc, air, late).reasons == \
        ("p99 fusion latency 80 ms > 50 ms",)
    assert assess(0.0, 6.0, 0.05, sp, mc, air, []).slips is None  # not observed


class GappyLink(InProcessLink):
    """The in-process link, but the GCS 'misses' the set-points of a 0.3 s window in the
    first ``bad`` trials it judges (the corrupted trial of a starved host)."""

    def __init__(self, arena, bad: int):
        super().__init__(arena)
        self.bad = bad

    def health_data(self, t0: float, t1: float):
        sp, mc, modes = super().health_data(t0, t1)
        if self.bad > 0:
            self.bad -= 1
            sp = [t for t in sp if not t0 + 2.0 < t < t0 + 2.3]
        return sp, mc, modes


def _run(bad: int):
    from gcs.inprocess import InProcessArena

    m = load_mission("missions/eight_antx_silc.yaml")
    m = replace(m, learning=replace(m.learning, iterations=2))
    arena = InProcessArena(m.vehicle, m.arena, seed=m.seed, profile=m.profile)
    arena.run(1.0)
    said: list[str] = []
    runner = MissionRunner(m, GappyLink(arena, bad), progress=said.append)
    try:
        return runner.run(), said
    except InvalidTrialError as exc:
        return exc, said


def test_an_invalid_trial_is_repeated_and_not_learnt_from():
    result, said = _run(bad=1)
    text = "\n".join(said)
    assert len(result.trials) == 2 and all(t.health.valid for t in result.trials)
    assert "trial j = 0: trial INVALID (set-point gap 3" in text
    assert "trial j = 0 (repeat 1): flying" in text and "not learning from it" in text
    assert result.trials[1].e_pos < 0.5 * result.trials[0].e_pos  # learnt from the valid one


def test_a_trial_that_stays_invalid_stops_the_mission():
    exc, said = _run(bad=10)
    assert isinstance(exc, InvalidTrialError)
    assert "trial j = 0 invalid in 3 tries (set-point gap 3" in str(exc)
    assert sum("INVALID" in s for s in said) == 3

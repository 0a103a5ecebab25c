"""``gcs review`` as a researcher would publish it (issue 17, item 5): the thesis' Table 9.4
only for the thesis' own mission, a validity column redone from the log (an occluded trial
is named invalid), PNG and SVG figures with the run id, vehicle and seed on each, North
and East plots scaled to the tracking curves with U_j on its own axis, an error-vs-time
plot and a one-page report.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.flightlog import FlightLog
from gcs.review import THESIS_SETUP, review, thesis_setup
from tests.gcs.flightlog import synth

REPO = Path(__file__).resolve().parents[3]
FIGURES = ("xy", "north", "east", "error", "e_pos")


def _mission(d: Path, name: str, **changes) -> Path:
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 2
    data["seed"] = 7
    for dotted, value in changes.items():
        sec = data
        *head, last = dotted.split(".")
        for k in head:
            sec = sec[k]
        sec[last] = value
    path = d / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("publish")
    out = {}
    for name, changes in (("thesis", {}), ("higher", {"trajectory.altitude": 1.5})):
        m = _mission(d, name, **changes)
        run = d / f"{name}-run"
        assert gcs_main(["fly", str(m), "--inprocess", "--out", str(run)]) == 0
        out[name] = run
    return out


@pytest.mark.parametrize("name", ["eight_antx_silc", "eight_antx_kilc"])
def test_the_thesis_missions_are_recognised(name):
    m = yaml.safe_load((REPO / "missions" / f"{name}.yaml").read_text())
    assert thesis_setup(m, "base", m["learning"]["algorithm"])[0]


@pytest.mark.parametrize(("change", "why"), [
    ({"controller": "l1"}, "controller"), ({"vehicle": "adam0"}, "vehicle"),
    ({"trajectory": {**THESIS_SETUP["trajectory"], "time_scale": 1.5}}, "trajectory"),
])
def test_other_missions_are_not_the_thesis(change, why):
    m = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    ok, note = thesis_setup({**m, **change}, "base", "s-ilc")
    assert not ok and note.startswith(why)
    assert not thesis_setup(m, "light", "s-ilc")[0]  # another profile of the vehicle
    assert not thesis_setup(m, "base", "q-ilc")[0]


def test_thesis_mission_report(runs, tmp_path):
    text, report = review(runs["thesis"] / "run.mcap", tmp_path)
    assert "thesis e_pos [m]" in text and "valid" in text
    assert [ln.split()[5] for ln in text.splitlines()[2:]] == ["yes", "yes"]
    md = report.read_text()
    assert md.startswith("# eight_antx_silc: s-ilc on antx, 2 trials")
    assert "| thesis e_pos [cm] |" in md and "| 42.2 |" in md and "all trials valid" in md
    assert f"| `{runs['thesis'].name}` | antx (base) | px4 | s-ilc | 7 | 0.05 s |" in md
    for stem in FIGURES:
        assert f"![{stem}]({stem}.png)" in md and f"[{stem}.svg]({stem}.svg)" in md
        assert (tmp_path / f"{stem}.png").stat().st_size > 20_000
        svg = (tmp_path / f"{stem}.svg").read_text()
        # the stamp is on every figure (SVG keeps text as glyphs: check its id comment)
        assert svg.count("<svg") == 1 and "run " in _svg_text(svg)
    assert len(md.splitlines()) < 45  # one page


def _svg_text(svg: str) -> str:
    """matplotlib writes each text as a path plus a ``<!-- text -->`` comment."""
    import re

    return " ".join(re.findall(r"<!-- (.*?) -->", svg))


def test_stamp_names_run_vehicle_and_seed(runs, tmp_path):
    review(runs["higher"] / "run.mcap", tmp_path)
    for stem in FIGURES:
        txt = _svg_text((tmp_path / f"{stem}.svg").read_text())
        assert f"run {runs['higher'].name} | vehicle antx (base) | px4 + s-ilc | seed 7" in txt


def test_other_mission_has_no_thesis_column(runs, tmp_path):
    text, report = review(runs["higher"] / "run.mcap", tmp_path)
    md = report.read_text()
    assert "thesis e_pos" not in text and "thesis e_pos" not in md
    assert "Thesis comparison: trajectory differs from the thesis'" in md


def test_north_plot_is_scaled_to_the_tracking(runs):
    """U_1 swings well past the reference (the learnt inversion), so a shared axis would
    squash the tracking curves: the top axis spans the tracking curves only."""
    import matplotlib.pyplot as plt

    from gcs import review_plots
    from gcs.learn import load_trials

    recs, _ = load_trials(runs["thesis"] / "run.mcap")
    figs = []
    orig = review_plots._save
    review_plots._save = lambda fig, *a: figs.append(fig) or Path("x.png")
    try:
        review_plots.axis_vs_time(recs, "north", Path("."), "stamp")
    finally:
        review_plots._save = orig
    top, bottom = figs[0].axes
    lo, hi = top.get_ylim()
    track = np.concatenate([recs[0].Y_d[:, 0], *[r.Y_j[:, 0] for r in recs]])
    u = np.concatenate([r.U_j[:, 0] for r in recs])
    assert lo <= track.min() and track.max() <= hi
    assert (hi - lo) < 1.2 * np.ptp(track)  # filled: at most 10 % padding each side
    assert np.ptp(u) > 1.5 * np.ptp(track)  # U_j needs its own axis
    assert bottom.get_ylim()[0] <= u.min() and u.max() <= bottom.get_ylim()[1]
    plt.close(figs[0])


def test_an_occluded_trial_is_named_invalid(tmp_path):
    """The synthetic run's mocap loses the body for 0.3 s inside the trial (frames at 3.99 s
    and 4.30 s): the review
    redoes trial_health.assess from the logged streams and names it."""
    with FlightLog(tmp_path, run_info={"vehicle": synth.VEH, "seed": 3}) as log:
        synth.write(log, 10.0, seed=0)
    text, report = review(tmp_path / "run.mcap", tmp_path / "review")
    assert text.splitlines()[2].split()[5] == "NO" and "thesis e_pos" not in text
    md = report.read_text()
    assert "**1 trial(s) invalid**" in md
    assert "- j = 0: mocap gap 310 ms > 100 ms" in md
    assert "| 0 | 1.23 | 100.0 | - | - | NO | 50 | 310 | 0 |" in md
    assert "Thesis comparison: no /provenance record" in md

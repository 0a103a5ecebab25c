"""Bad logs (issue 15, item 6): ``gcs review``, ``gcs learn`` and ``python -m gcs.flightlog
summary`` give one line on stderr and exit 2 for a missing, empty, text, binary, foreign or
directory path and for hostile ``/iteration`` records, and say "truncated at <time>" for a cut
log (reviewing the trials that are complete)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from mcap.writer import Writer

from gcs.cli import main as gcs_main
from gcs.flightlog import FlightLog
from gcs.flightlog.__main__ import main as flightlog_main
from tests.gcs.flightlog import synth

TOOLS = {
    "review": lambda p, out: gcs_main(["review", str(p), "--out", str(out)]),
    "learn": lambda p, out: gcs_main(["learn", str(p)]),
    "summary": lambda p, out: flightlog_main(["summary", str(p)]),
}


@pytest.fixture(scope="module")
def two_trials(tmp_path_factory):
    """A 3 s synthetic run with the stop records of trials 0 (early in the file) and 1."""
    d = tmp_path_factory.mktemp("two")
    calls = list(synth.calls(3.0, seed=3))
    stop = next(a[0] for name, a, _ in calls if name == "log_iteration")
    with FlightLog(d) as w:
        w.log_iteration(replace(stop, t=0.5, j=0, last=False))
        for name, a, kw in calls:
            getattr(w, name)(*((replace(stop, j=1),) if name == "log_iteration" else a), **kw)
    return d / "run.mcap"


def _run(tool, path, tmp_path, capsys):
    code = TOOLS[tool](path, tmp_path / "out")
    out, err = capsys.readouterr()
    return code, out, err


def _foreign(path):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("foo.Bar", "jsonschema", b"{}")
        ch = w.register_channel("/camera/points", "json", sid)
        w.add_message(ch, 1, b'{"x": 1}', 1)
        w.add_message(ch, 2, b"not json", 2)
        w.finish()


def _learnfly_like(path, records):
    """An MCAP with learnfly's ``run`` metadata and these raw ``/iteration`` payloads."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("run", {"mission": "hostile"})
        ch = w.register_channel("/iteration", "json", w.register_schema("x", "jsonschema",
                                                                       b"{}"))
        for i, r in enumerate(records):
            w.add_message(ch, i, r if isinstance(r, bytes) else json.dumps(r).encode(), i)
        w.finish()


def _stop(**changes):
    calls = synth.calls(3.0, seed=3)
    stop = next(a[0] for name, a, _ in calls if name == "log_iteration").to_dict()
    stop.update(changes)
    return stop


BAD_FILES = {
    "missing": (lambda p: None, "no such file"),
    "empty": (lambda p: p.write_bytes(b""), "is empty"),
    "text": (lambda p: p.write_text("hello, world\n" * 50), "is not an MCAP file"),
    "binary": (lambda p: p.write_bytes(bytes(range(256)) * 8), "is not an MCAP file"),
    "magic_only": (lambda p: p.write_bytes(b"\x89MCAP0\r"), "cut inside the MCAP magic"),
    "directory": (lambda p: p.mkdir(), "is a directory"),
    "foreign": (_foreign, "is an MCAP file but not a learnfly run log"),
}


@pytest.mark.parametrize("tool", sorted(TOOLS))
@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_bad_file_is_one_line_and_exit_2(kind, tool, tmp_path, capsys):
    make, message = BAD_FILES[kind]
    path = tmp_path / "run.mcap"
    make(path)
    code, out, err = _run(tool, path, tmp_path, capsys)
    assert code == 2 and message in err and str(path) in err
    assert err.count("\n") == 1 and "Traceback" not in err


HOSTILE_RECORDS = {
    "not_json": b"{oops",
    "nan_table": _stop(U_j=[[float("nan"), 0.0]] * 60),
    "shape_mismatch": _stop(Y_j=[[0.0, 0.0]] * 3),
    "U_next_shape": _stop(U_next=[[0.0, 0.0]] * 3),
    "t_ilc_zero": _stop(t_ilc=0.0),
    "huge_j": _stop(j=10**12),
    "negative_shift": _stop(shift=-5),
    "list_tag": _stop(case=["a", "b"]),
    "params_object": _stop(params={"P0": {"deep": 1}}),
    "bad_phase": _stop(phase="middle"),
    "algorithm_number": _stop(algorithm=7),
    "last_text": _stop(last="yes"),
}


@pytest.mark.parametrize("tool", ["learn", "review"])
@pytest.mark.parametrize("kind", sorted(HOSTILE_RECORDS))
def test_hostile_iteration_record_is_one_line_and_exit_2(kind, tool, tmp_path, capsys):
    path = tmp_path / "run.mcap"
    _learnfly_like(path, [HOSTILE_RECORDS[kind]])
    code, out, err = _run(tool, path, tmp_path, capsys)
    assert code == 2 and str(path) in err and err.count("\n") == 1, err
    assert "Traceback" not in err


@pytest.mark.parametrize("fraction", [0.02, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.99])
def test_truncated_log_says_where_and_reviews_what_is_complete(fraction, two_trials, tmp_path,
                                                                capsys):
    data = two_trials.read_bytes()
    path = tmp_path / "run.mcap"
    path.write_bytes(data[: int(fraction * len(data))])
    results = {tool: _run(tool, path, tmp_path, capsys) for tool in TOOLS}
    code, out, err = results["summary"]
    assert code == 0 and f"{path}: truncated at " in out
    for tool in ("review", "learn"):
        code, out, err = results[tool]
        assert "Traceback" not in err and f"{path}: truncated at " in out + err, (tool, err)
        if code == 2:  # cut before a complete trial: one line, nothing to review
            assert err.count("\n") == 1 and "no iteration records of a complete trial" in err
        else:
            assert code in (0, 1)
    code, out, err = results["review"]
    if fraction == 0.99:  # both trials' stop records are intact
        assert code == 0 and "reviewing the 2 complete trial(s)" in out
    if code == 0:
        rows = [ln for ln in out.splitlines() if ln.startswith("  0 ") or ln.startswith("  1 ")]
        assert len(rows) == (2 if fraction == 0.99 else 1)


def test_complete_log_has_no_warning(two_trials, tmp_path, capsys):
    code, out, err = _run("review", two_trials, tmp_path, capsys)
    assert code == 0 and "truncated" not in out + err and "reviewing" not in out
    code, out, err = _run("learn", two_trials, tmp_path, capsys)
    assert code in (0, 1) and "warning" not in err and out.startswith("j = 0: recomputed U_1")


def test_undecodable_messages_are_counted_not_called_truncated(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    _learnfly_like(path, [b"{oops", _stop(phase="start")])
    code, out, err = _run("summary", path, tmp_path, capsys)
    assert code == 0 and "closed cleanly" in out
    assert "/iteration: 1 message(s) could not be decoded and were skipped" in out

"""FlightLog writer and read_log reader: exact round trip, chunk bound, standard reader,
truncation recovery, non-finite refusal, flush cadence, CLI."""

from __future__ import annotations

import io
import json
import math
from collections import defaultdict
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

from gcs.flightlog import MAX_CHUNK, FlightLog, LogError, read_iterations, read_log
from gcs.flightlog.__main__ import main as cli_main
from learnfly.records import IterationRecord, SetpointRecord
from tests.gcs.flightlog import synth

DURATION = 10.0


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("run")
    with FlightLog(d, run_info={"vehicle": synth.VEH, "seed": 0}) as log:
        n_ok = synth.write(log, DURATION, seed=0)
    assert n_ok == sum(1 for _ in synth.calls(DURATION, 0))
    return d / "run.mcap"


def _ns(t: float) -> int:
    return round(t * 1e9)


def _expected(duration: float = DURATION, seed: int = 0) -> dict[str, list[tuple[int, object]]]:
    """What each topic must hold, computed from the calls independently of the writer."""
    v = synth.VEH
    exp: dict[str, list[tuple[int, object]]] = defaultdict(list)
    tracking = None
    for name, a, kw in synth.calls(duration, seed):
        if name == "log_truth":
            _, t, p, q, vel, w = a
            exp[f"/world/{v}/truth"].append((_ns(t), (list(p), list(q))))
            exp[f"/world/{v}/tf"].append((_ns(t), (list(p), list(q))))
            exp[f"/world/{v}/truth/twist"].append((_ns(t), (list(vel), list(w))))
        elif name == "log_mocap":
            _, tc, p, q, valid = a
            if valid != tracking:
                tracking = valid
                exp[f"/mocap/{v}/tracking"].append((_ns(kw["t_publish"]), valid))
            if valid:
                exp[f"/mocap/{v}/pose"].append((_ns(kw["t_publish"]), (list(p), list(q), tc)))
        elif name == "log_setpoint":
            rec = a[1]
            exp[f"/fcc/{v}/setpoint"].append((_ns(rec.t), (rec.k, list(rec.position))))
        elif name == "log_status":
            exp[f"/fcc/{v}/status"].append((_ns(a[1]), a[2]["last_setpoint"]))
        elif name == "log_telemetry":
            exp[f"/fcu/{v}/telemetry"].append((_ns(a[1]), list(a[2]["position"])))
        elif name == "event":
            exp["/events"].append((_ns(a[0]), a[1]))
        elif name == "mark_iteration":
            exp["/iteration"].append((_ns(a[0]), a[2]))
        elif name == "log_iteration":
            exp["/iteration"].append((_ns(a[0].t), a[0].phase))
            if a[0].phase == "stop" and a[0].Y_j is not None:  # the 3D paths of the trial
                exp["/scene/paths"].append((_ns(a[0].t), a[0].j))
    return exp


def _pq(m: dict) -> tuple[list[float], list[float]]:
    pose = m["pose"]
    p, q = pose["position"], pose["orientation"]
    return [p["x"], p["y"], p["z"]], [q["w"], q["x"], q["y"], q["z"]]


def test_round_trip_is_exact(run):
    log = read_log(run)
    assert log.complete and log.error is None
    exp = _expected()
    assert set(log.topics) == set(exp) | {"/world/tf"}
    v = synth.VEH
    for topic, rows in exp.items():
        td = log[topic]
        assert len(td) == len(rows), topic
        np.testing.assert_array_equal(td.log_time_ns, [r[0] for r in rows])
    # values: binary64 survives protobuf doubles and JSON repr exactly, so compare with ==
    for m, (_, (p, q)) in zip(log[f"/world/{v}/truth"].messages, exp[f"/world/{v}/truth"],
                              strict=True):
        assert _pq(m) == (p, q)
    for m, (_, (p, q)) in zip(log[f"/world/{v}/tf"].messages, exp[f"/world/{v}/tf"],
                              strict=True):
        assert m["parent_frame_id"] == "ned" and m["child_frame_id"] == v
        t, r = m["translation"], m["rotation"]
        assert ([t["x"], t["y"], t["z"]], [r["w"], r["x"], r["y"], r["z"]]) == (p, q)
    for m, (_, (vel, w)) in zip(log[f"/world/{v}/truth/twist"].messages,
                                exp[f"/world/{v}/truth/twist"], strict=True):
        assert (m["velocity"], m["rates"], m["armed"], m["on_ground"]) == (vel, w, True, False)
    mocap = log[f"/mocap/{v}/pose"]
    for m, (_, (p, q, tc)) in zip(mocap.messages, exp[f"/mocap/{v}/pose"], strict=True):
        assert _pq(m) == (p, q) and m["timestamp"] == _ns(tc) and m["frame_id"] == "ned"
    assert [m["valid"] for m in log[f"/mocap/{v}/tracking"].messages] == [True, False, True]
    sp = log[f"/fcc/{v}/setpoint"]
    assert [(m["k"], m["position"]) for m in sp.messages] == \
        [r[1] for r in exp[f"/fcc/{v}/setpoint"]]
    assert [m["last_setpoint"] for m in log[f"/fcc/{v}/status"].messages] == \
        [r[1] for r in exp[f"/fcc/{v}/status"]]
    assert [m["position"] for m in log[f"/fcu/{v}/telemetry"].messages] == \
        [r[1] for r in exp[f"/fcu/{v}/telemetry"]]
    ev = log["/events"].messages
    assert [e["message"] for e in ev] == [r[1] for r in exp["/events"]]
    assert [e["level"] for e in ev] == ["INFO", "WARNING"]
    # the poses() convenience gives [w, x, y, z] arrays
    P = mocap.poses()
    assert P["position"].shape == (len(mocap), 3) and P["quaternion"].shape == (len(mocap), 4)
    # log time = publish time, stamp = capture time, 5 ms apart (to the ns rounding)
    np.testing.assert_allclose(P["t"] - P["stamp"], 0.005, atol=2e-9)


def test_rates_and_metadata(run):
    log = read_log(run)
    rows = {r["topic"]: r for r in log.summary()}
    v = synth.VEH
    # counts over [0, 10] s are exact, so the mean rates are exact to float rounding
    for topic, hz in [(f"/world/{v}/truth", 240), (f"/world/{v}/tf", 240),
                      (f"/fcc/{v}/setpoint", 20), (f"/fcc/{v}/status", 20),
                      (f"/fcu/{v}/telemetry", 50)]:
        assert rows[topic]["rate_hz"] == pytest.approx(hz, rel=1e-9), topic
    assert rows[f"/mocap/{v}/pose"]["count"] == 1001 - 30  # 0.3 s occlusion at 100 Hz
    run_md = log.metadata["run"]
    assert run_md["vehicle"] == synth.VEH and "sim time" in run_md["time_base"]
    assert math.isfinite(float(run_md["start_wall_time_unix"]))
    # the newest message is the last mocap frame, published 5 ms after its capture at 10 s
    assert log.last_log_time_ns == _ns(DURATION + 0.005)
    assert log.metadata["run_end"]["last_log_time_ns"] == str(log.last_log_time_ns)


def test_iterations_hold_the_learning_data(run):
    its = read_iterations(run)
    assert [(i["j"], i["phase"]) for i in its] == [(0, "start"), (0, "stop")]
    (stop,) = [a[0] for name, a, _ in synth.calls(DURATION, 0) if name == "log_iteration"]
    got = IterationRecord.from_dict(its[1])
    for name in ("markov", "U_j", "Y_j", "Y_d", "U_next"):  # exact: JSON repr of binary64
        np.testing.assert_array_equal(getattr(got, name), getattr(stop, name), name)
    assert got.params == stop.params and (got.t_ilc, got.shift) == (synth.T_ILC, 1)
    assert math.isnan(got.update_seconds) and its[1]["update_seconds"] is None


def test_chunks_at_most_32k(run):
    """Checked with mcap's own stream reader, not read_log."""
    sizes = []
    with open(run, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                n = sum(isinstance(r, Message) for r in breakup_chunk(rec, validate_crc=True))
                sizes.append((rec.uncompressed_size, n))
    assert len(sizes) > 10
    # a single message bigger than 2 KiB (the iteration record with its tables) is alone
    assert all(s <= MAX_CHUNK for s, n in sizes if n > 1), max(sizes)
    assert any(n == 1 and s > 2048 for s, n in sizes)


def test_standard_mcap_reader_opens_it(run):
    exp = _expected()
    with open(run, "rb") as f:
        r = make_reader(f)
        stats = r.get_summary().statistics
        counts: dict[str, int] = defaultdict(int)
        pb = DecoderFactory()
        for schema, ch, msg in r.iter_messages(log_time_order=True):
            counts[ch.topic] += 1
            if ch.message_encoding == "json":
                json.loads(msg.data, parse_constant=_no_constants)  # strict JSON
            else:
                assert schema.name.startswith("foxglove.") and schema.encoding == "protobuf"
                assert pb.decoder_for(ch.message_encoding, schema)(msg.data) is not None
    assert {k: counts[k] for k in exp} == {k: len(v) for k, v in exp.items()}
    assert stats.message_count == sum(counts.values())


def _no_constants(name: str) -> None:
    raise AssertionError(f"non-standard JSON constant {name}")


def test_truncated_file_recovers_a_prefix(tmp_path):
    """Cut a 3 s run at seeded random offsets: read_log never raises and returns, per topic,
    a prefix of the full messages, growing with the offset."""
    with FlightLog(tmp_path / "full") as w:
        synth.write(w, 3.0, seed=3)
    run = tmp_path / "full" / "run.mcap"
    full = read_log(run)
    data = run.read_bytes()
    rng = np.random.default_rng(4)
    cuts = sorted({0, 7, 8, 100, len(data) - 1, *rng.integers(9, len(data), 40).tolist()})
    last_n = -1
    for cut in cuts:
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        if cut < 8:  # nothing but (part of) the magic: not a log
            with pytest.raises(LogError, match="empty|cut inside the MCAP magic"):
                read_log(p)
            continue
        log = read_log(p)
        assert not log.complete and log.error is not None
        assert log.bytes_ok <= cut
        for topic, td in log.topics.items():
            n = len(td)
            np.testing.assert_array_equal(td.log_time_ns, full[topic].log_time_ns[:n])
            assert td.messages == full[topic].messages[:n]
        assert log.n_messages >= last_n
        last_n = log.n_messages
    assert last_n == full.n_messages  # cutting only the closing magic loses no message


def test_flush_cadence_bounds_what_an_open_file_lacks(tmp_path):
    """While the writer is open, the bytes on disk hold everything up to the last flush:
    at most flush_period (+ one sample) of sim time behind the newest message."""
    for period in (0.05, 0.2):
        d = tmp_path / f"p{period}"
        log = FlightLog(d, flush_period=period).open()
        worst = 0.0
        for name, a, kw in synth.calls(3.0, seed=2):
            getattr(log, name)(*a, **kw)
            if name == "log_truth" and round(a[1] * 240) % 97 == 0:
                seen = read_log(d / "run.mcap")
                lag = (log.last_t_ns - (seen.last_log_time_ns or 0)) / 1e9
                worst = max(worst, lag)
        log.close()
        assert worst <= period + 1 / 240 + 1e-9, (period, worst)


def test_non_finite_is_refused_not_fatal(tmp_path):
    v = synth.VEH
    with FlightLog(tmp_path) as log:
        assert log.log_truth(v, 0.0, [0, 0, -1], [1, 0, 0, 0], [0, 0, 0], [0, 0, 0])
        assert not log.log_truth(v, 0.1, [np.nan, 0, -1], [1, 0, 0, 0], [0, 0, 0], [0, 0, 0])
        assert not log.log_truth(v, 0.1, [0, 0, -1], [1, 0, 0, 0], [np.inf, 0, 0], [0, 0, 0])
        assert not log.log_mocap(v, 0.1, [0, 0, 0], [np.nan, 0, 0, 0])
        assert not log.log_setpoint(v, SetpointRecord(0.1, 0, 3, (1.0, float("nan"), -2.0)))
        assert not log.log_telemetry(v, 0.1, {"position": np.array([0.0, np.nan, 0.0])})
        assert not log.mark_iteration(0.1, 0, "stop", Y_j=np.full((4, 3), np.nan))
        assert not log.log_status(v, float("nan"), {"mode": "HOLD"})
        assert not log.log_status(v, -1.0, {"mode": "HOLD"})
        assert log.log_status(v, 0.2, {"mode": "HOLD", "yaw_sp": None})  # None = not set
        for k in range(120):
            log.log_setpoint(v, SetpointRecord(0.3 + k / 20, 0, k, (0.0, 0.0, np.nan)))
        assert log.log_setpoint(v, SetpointRecord(7.0, 0, 1, (0.0, 0.0, -2.0)))
    out = read_log(tmp_path / "run.mcap")
    assert out.complete
    assert len(out[f"/world/{v}/truth"]) == 1 and len(out[f"/fcc/{v}/setpoint"]) == 1
    assert out[f"/fcc/{v}/status"].messages == [{"t": 0.2, "mode": "HOLD", "yaw_sp": None}]
    texts = [e["message"] for e in out["/events"].messages]
    assert all(e["level"] == "WARNING" for e in out["/events"].messages)
    sp = [x for x in texts if f"/fcc/{v}/setpoint" in x]
    # 121 refusals on that topic: events on the 1st, 10th and 100th only
    assert [x.split(":")[0] for x in sp] == [f"refused message #{n} on /fcc/{v}/setpoint"
                                             for n in (1, 10, 100)]
    assert out.metadata["run_end"][f"refused:/fcc/{v}/setpoint"] == "121"


def test_constructor_and_open_errors(tmp_path):
    with pytest.raises(ValueError, match="flush_period"):
        FlightLog(tmp_path, flush_period=0.0)
    with pytest.raises(ValueError, match="chunk_size"):
        FlightLog(tmp_path, chunk_size=1 << 20)
    FlightLog(tmp_path).open().close()
    with pytest.raises(FileExistsError, match="run.mcap"):
        FlightLog(tmp_path).open()
    log = FlightLog(tmp_path, name="b.mcap")
    assert not log.log_status("antx", 0.0, {})  # not open: refused, no crash
    with pytest.raises(ValueError, match="phase"):
        FlightLog(tmp_path, name="c.mcap").open().mark_iteration(0.0, 0, "middle")


def test_cli_summary_on_truncated_file(run, tmp_path):
    p = tmp_path / "cut.mcap"
    data = run.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli_main(["summary", str(p)]) == 0
    text = buf.getvalue()
    assert f"{p}: truncated at t = " in text and f"/world/{synth.VEH}/truth" in text
    assert "foxglove.PoseInFrame" in text
    buf = io.StringIO()
    with redirect_stdout(buf):
        cli_main(["summary", str(run)])
    assert "closed cleanly" in buf.getvalue() and "240.00" in buf.getvalue()

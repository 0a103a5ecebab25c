"""Property-based fuzzing (hypothesis) of every Zenoh payload decoder and of the mission
loader (issue 15, item 8): whatever the input, a decoder returns a value that keeps its
contract (finite, in range, sized) or raises its own error, never anything else."""

from __future__ import annotations

import json
import logging
import math
import struct

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from learnfly import commands as cmds
from learnfly import messages as msg
from learnfly.intake import Drops
from learnfly.payloads import REGISTRY, TRUTH, PayloadError, decode
from learnfly.records import IterationRecord, RecordError, SetpointRecord

LOG = logging.getLogger("test.fuzz")
FAST = settings(max_examples=300, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
json_leaf = st.none() | st.booleans() | st.integers(-10**30, 10**30) | floats | \
    st.text(max_size=20)
json_value = st.recursive(json_leaf, lambda c: st.lists(c, max_size=5) |
                          st.dictionaries(st.text(max_size=8), c, max_size=5), max_leaves=30)


class Sample:
    def __init__(self, raw: bytes):
        self.key_expr = "learnfly/fuzz"
        self.payload = self
        self._raw = raw

    def to_bytes(self) -> bytes:
        return self._raw


def _packed(schema, values: list[float]) -> bytes:
    """A payload of ``schema`` with the given (possibly hostile) numbers."""
    flat, i = [], 0
    for f in schema.fields:
        for _ in range(f.count):
            v = values[i % len(values)]
            if f.fmt == "B":
                v = int(abs(v)) % 256 if math.isfinite(v) else 255
            flat.append(v)
            i += 1
    return struct.pack("<BB", schema.schema_id, schema.version) + schema.struct.pack(*flat)


def _f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0] if abs(v) < 3e38 or not \
        math.isfinite(v) else math.copysign(math.inf, v)


@FAST
@given(st.binary(max_size=64))
def test_binary_decode_takes_any_bytes(raw):
    try:
        schema, values = decode(raw)
    except PayloadError:
        return
    assert (schema.schema_id, schema.version) in REGISTRY and len(raw) == schema.size


@FAST
@given(st.lists(floats.map(_f32) | st.integers(0, 255).map(float), min_size=1, max_size=12))
def test_mocap_decoder_keeps_its_contract(values):
    raw = _packed(msg.MOCAP, values)
    try:
        m = msg.decode_mocap(raw)
    except PayloadError as exc:
        assert exc.reason in ("range", "fields", "decode")
        return
    assert math.isfinite(m["capture_time"]) and m["valid"] in (0, 1)
    if m["valid"]:
        assert all(math.isfinite(v) and abs(v) <= 1e3 for v in m["position"])
        assert abs(sum(v * v for v in m["quaternion"]) - 1.0) <= 0.02


@FAST
@given(st.lists(floats.map(_f32) | st.integers(0, 255).map(float), min_size=1, max_size=16))
def test_truth_decoder_keeps_its_contract(values):
    try:
        m = msg.decode_truth(_packed(TRUTH, values))
    except PayloadError:
        return
    assert all(math.isfinite(v) for k in ("position", "velocity", "rates", "quaternion")
               for v in m[k]) and math.isfinite(m["t"]) and 0 <= m["flags"] <= 3


@FAST
@given(st.binary(max_size=200) | json_value.map(lambda v: json.dumps(v).encode()) |
       st.dictionaries(st.sampled_from(["v", "t", "x"]), json_value).map(
           lambda d: json.dumps(d).encode()))
def test_json_decoder_keeps_its_contract(raw):
    try:
        m = msg.decode_json(raw)
    except PayloadError:
        return
    assert isinstance(m, dict) and m["v"] == 1
    assert m.get("t") is None or math.isfinite(m["t"])


@FAST
@given(st.binary(max_size=120), floats)
def test_receive_never_raises(raw, now):
    drops = Drops()
    for decoder in (msg.decode_mocap, msg.decode_truth, msg.decode_json):
        out = msg.receive(Sample(raw), decoder, "fuzz", LOG, now=now, drops=drops)
        assert out is None or isinstance(out, dict)
    out = cmds.receive(Sample(raw), LOG, now=now, drops=drops)
    assert out is None or isinstance(out[1], tuple(cmds.KINDS.values()))


FIELDS = {kind: [f for f in cls.__dataclass_fields__] for kind, cls in cmds.KINDS.items()}


@st.composite
def command_objects(draw):
    kind = draw(st.sampled_from(sorted(cmds.KINDS)))
    names = draw(st.lists(st.sampled_from(FIELDS[kind] + ["t", "extra"]), unique=True,
                          max_size=6)) if FIELDS[kind] else []
    d = {"v": 1, "cmd": kind}
    for name in names:
        if name == "U" and draw(st.booleans()):
            d[name] = draw(st.lists(st.lists(floats, min_size=2, max_size=3), min_size=1,
                                    max_size=4))
        elif name == "position" and draw(st.booleans()):
            d[name] = draw(st.lists(floats | st.integers(-10**400, 10**400), min_size=3,
                                    max_size=3))
        else:
            d[name] = draw(json_value)
    return d


@FAST
@given(command_objects())
def test_command_decoder_keeps_its_contract(d):
    raw = json.dumps(d).encode()  # NaN/Infinity as JSON constants: the attacker's spelling
    try:
        t, cmd = cmds.decode(raw)
    except cmds.CommandError:
        return
    wire = cmds.to_dict(cmd)
    for v in json.loads(json.dumps(wire, allow_nan=False)).values():  # all finite
        assert not isinstance(v, float) or math.isfinite(v)
    t2, again = cmds.decode(cmds.encode(0.0 if math.isnan(t) else t, cmd))
    assert cmds.to_dict(again) == wire


@FAST
@given(st.dictionaries(st.sampled_from(["t", "j", "k", "position", "phase", "U_j", "Y_j",
                                        "Y_d", "U_next", "markov", "t_ilc", "algorithm",
                                        "params", "case", "last", "e_pos", "shift"]),
                       json_value, max_size=12))
def test_record_decoders_keep_their_contract(d):
    for cls in (SetpointRecord, IterationRecord):
        try:
            rec = cls.from_dict(d)
        except RecordError:
            continue
        assert math.isfinite(rec.t) and isinstance(rec.j, int)


BASE = yaml.safe_load(open(__file__.rsplit("/tests/", 1)[0] + "/missions/eight_antx_silc.yaml"))


def _leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, (*prefix, k))
        else:
            yield (*prefix, k)


LEAVES = list(_leaves(BASE))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(LEAVES), json_value), min_size=1, max_size=4),
       st.text(max_size=200))
def test_mission_loader_refuses_or_loads(tmp_path, changes, junk):
    from gcs.mission import Mission, load_mission
    from learnfly.config import ConfigError

    data = json.loads(json.dumps(BASE))
    for path, value in changes:
        d = data
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    for text in (yaml.safe_dump(data), junk):
        p = tmp_path / "fuzz.yaml"
        p.write_text(text)
        try:
            m = load_mission(p)
        except ConfigError as exc:
            assert str(p) in str(exc)
            continue
        assert isinstance(m, Mission) and m.learning.iterations >= 1

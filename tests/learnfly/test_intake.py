"""Hostile input at the contract boundary (issue 15, item 1): ``learnfly.messages.receive``
drops every bad message without raising, counts it per key and reason, and logs at most one
line per key and reason per second; the typed commands refuse every case of the issue."""

from __future__ import annotations

import json
import logging
import math
import socket
import struct
import time

import pytest

from learnfly import commands as cmds
from learnfly import messages as msg
from learnfly.intake import Drops
from learnfly.payloads import TRUTH, encode, encode_truth

LOG = logging.getLogger("test.intake")
POSE = dict(position=(0.0, 0.0, -2.0), quaternion=(1.0, 0.0, 0.0, 0.0))


class Sample:
    """What a Zenoh callback gets: ``key_expr`` and ``payload.to_bytes()``."""

    def __init__(self, raw: bytes, key: str = "learnfly/mocap/antx/pose"):
        self.key_expr = key
        self.payload = self
        self._raw = raw

    def to_bytes(self) -> bytes:
        return self._raw


def _mocap_raw(t: float, position=(0.0, 0.0, -2.0), quaternion=(1.0, 0, 0, 0), valid=1):
    return encode(msg.MOCAP, capture_time=t, position=position, quaternion=quaternion,
                  valid=valid)


def _truth_raw(t: float, **changes):
    v = dict(t=t, position=(0, 0, -2), quaternion=(1, 0, 0, 0), velocity=(0, 0, 0),
             rates=(0, 0, 0), flags=2)
    v.update(changes)
    return encode(TRUTH, **v)


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


BAD_MOCAP = {  # the single hostile frames of the issue and their reason
    "capture_time_inf": (_mocap_raw(math.inf), "range"),
    "capture_time_nan": (_mocap_raw(math.nan), "range"),
    "far_future": (_mocap_raw(1.0e6), "future"),
    "distant_past": (_mocap_raw(-50.0), "past"),
    "position_nan": (_mocap_raw(10.0, position=(math.nan, 0, 0)), "range"),
    "position_far": (_mocap_raw(10.0, position=(5e3, 0, 0)), "range"),
    "quaternion_zero": (_mocap_raw(10.0, quaternion=(0, 0, 0, 0)), "range"),
    "valid_7": (_mocap_raw(10.0, valid=7), "range"),
    "short": (b"\x02\x01\x00", "decode"),
    "unknown_schema": (b"\x63\x01" + bytes(40), "decode"),
    "truth_as_mocap": (encode_truth(10.0, (0, 0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0),
                                    False, True), "fields"),
    "oversize": (bytes(4096), "size"),
}


@pytest.mark.parametrize("kind", sorted(BAD_MOCAP))
def test_bad_mocap_frame_is_dropped_and_counted(kind):
    raw, reason = BAD_MOCAP[kind]
    drops = Drops()
    assert msg.receive(Sample(raw), msg.decode_mocap, "mocap", LOG, now=10.0,
                       drops=drops) is None
    assert drops.snapshot() == {"learnfly/mocap/antx/pose": {reason: 1}}


def test_good_frames_pass_and_the_window_is_the_receivers():
    drops = Drops()
    for t in (10.0, 10.0 + 0.99, 10.0 - 4.99):
        assert msg.receive(Sample(_mocap_raw(t)), msg.decode_mocap, "mocap", LOG, now=10.0,
                           drops=drops)["capture_time"] == t
    # an occluded frame may carry anything but a finite stamp
    m = msg.receive(Sample(_mocap_raw(10.0, position=(math.nan,) * 3, valid=0)),
                    msg.decode_mocap, "mocap", LOG, now=10.0, drops=drops)
    assert m["valid"] == 0
    # before the receiver has a clock (-inf) stamps are not compared
    assert msg.receive(Sample(_mocap_raw(1e6)), msg.decode_mocap, "mocap", LOG,
                       now=-math.inf, drops=drops) is not None
    assert drops.total == 0


@pytest.mark.parametrize(("changes", "reason"), [
    (dict(t=math.inf), "range"), (dict(t=1e6), "future"), (dict(velocity=(1e6, 0, 0)), "range"),
    (dict(quaternion=(2, 0, 0, 0)), "range"), (dict(flags=200), "range"),
    (dict(rates=(math.nan, 0, 0)), "range")])
def test_bad_truth_is_dropped(changes, reason):
    drops = Drops()
    raw = _truth_raw(changes.pop("t", 10.0), **changes)
    assert msg.receive(Sample(raw, "learnfly/world/antx/truth"), msg.decode_truth, "truth",
                       LOG, now=lambda: 10.0, drops=drops) is None
    assert drops.counts == {("learnfly/world/antx/truth", reason): 1}


BAD_JSON = {
    "not_json": (b"{nope", "decode"),
    "no_version": (b'{"t": 1.0}', "fields"),
    "nan_constant": (b'{"v": 1, "t": NaN}', "range"),
    "t_text": (b'{"v": 1, "t": "soon"}', "range"),
    "t_future": (b'{"v": 1, "t": 1e6}', "future"),
    "huge_int": (b'{"v": 1, "t": 1, "x": ' + b"9" * 5000 + b"}", "range"),
    "deep": (b"[" * 100_000 + b"]" * 100_000, "decode"),
    "oversize": (b'{"v": 1, "pad": "' + b"x" * (9 << 20) + b'"}', "size"),
    "not_utf8": (b'{"v": 1, "t": "\xff"}', "decode"),
}


@pytest.mark.parametrize("kind", sorted(BAD_JSON))
def test_bad_json_is_dropped(kind):
    raw, reason = BAD_JSON[kind]
    drops = Drops()
    assert msg.receive(Sample(raw, "learnfly/fcc/antx/status"), msg.decode_json, "status",
                       LOG, now=10.0, drops=drops) is None
    assert drops.snapshot() == {"learnfly/fcc/antx/status": {reason: 1}}


def _cmd(**fields) -> bytes:
    return json.dumps({"v": 1, "t": 10.0, **fields}).encode()


TABLE = dict(cmd="table", t_ilc=0.05, U=[[0.0, 0.0]] * 4, start=12.0)
HOSTILE_COMMANDS = {  # the single commands, and their kin
    "table_iteration_1e999": _cmd(**TABLE, iteration=1e999),
    "table_start_nan": _cmd(**TABLE).replace(b'"start": 12.0', b'"start": NaN'),
    "table_start_minus_inf": _cmd(**TABLE).replace(b'"start": 12.0', b'"start": -Infinity'),
    "table_U_nan": _cmd(**{**TABLE, "U": [[0.0, 0.0]]}).replace(b"[[0.0, 0.0]]",
                                                               b"[[NaN, 0.0]]"),
    "table_U_ragged": _cmd(**{**TABLE, "U": [[0.0, 0.0], [1.0]]}),
    "table_U_text": _cmd(**{**TABLE, "U": "abc"}),
    "table_U_huge_int": _cmd(**{**TABLE, "U": [[0, 0]]}).replace(b"[[0, 0]]",
                                                                 b"[[" + b"9" * 400 + b", 0]]"),
    "table_interpolation_list": _cmd(**TABLE, interpolation=["zoh"]),
    "goto_yaw_text": _cmd(cmd="goto", position=[0, 0, -2], yaw="abc"),
    "goto_yaw_nan": _cmd(cmd="goto", position=[0, 0, -2]).replace(b"-2]", b"-2], \"yaw\": NaN"),
    "goto_position_1e999": _cmd(cmd="goto", position=[1e999, 0, -2]),
    "goto_position_dict": _cmd(cmd="goto", position={"a": 1, "b": 2, "c": 3}),
    "goto_two_numbers": _cmd(cmd="goto", position=[0, 0]),
    "takeoff_huge_int": _cmd(cmd="takeoff").replace(b'"takeoff"', b'"takeoff", "altitude": '
                                                                   + b"1" * 400),
    "takeoff_bool": _cmd(cmd="takeoff", altitude=True),
    "unknown_kind": _cmd(cmd="selfdestruct"),
    "unknown_field": _cmd(cmd="arm", force=True),
    "kind_list": _cmd(cmd=["arm"]),
    "controller_long": _cmd(cmd="controller", name="x" * 1000),
    "t_inf": _cmd(cmd="arm").replace(b'"t": 10.0', b'"t": Infinity'),
    "t_future": _cmd(cmd="arm").replace(b'"t": 10.0', b'"t": 1e7'),
}


@pytest.mark.parametrize("kind", sorted(HOSTILE_COMMANDS))
def test_hostile_command_is_refused_and_counted(kind):
    drops = Drops()
    raw = HOSTILE_COMMANDS[kind]
    if kind != "t_future":
        with pytest.raises(cmds.CommandError):
            cmds.decode(raw)
    assert cmds.receive(Sample(raw, "learnfly/fcc/antx/command"), LOG, now=10.0,
                        drops=drops) is None
    assert drops.total == 1


def test_good_command_passes_receive():
    t, cmd = cmds.receive(Sample(_cmd(cmd="goto", position=[1, 2, -2], yaw=0.5)), LOG,
                          now=10.0)
    assert t == 10.0 and cmd == cmds.Goto((1.0, 2.0, -2.0), 0.5)


class Boom:
    key_expr = "learnfly/x"

    @property
    def payload(self):
        raise RuntimeError("the transport broke")


def test_nothing_raises_out_of_receive():
    drops = Drops()

    def decoder(raw):
        raise ZeroDivisionError("a decoder bug")

    assert msg.receive(Sample(b"x", "k"), decoder, "x", LOG, drops=drops) is None
    assert msg.receive(Boom(), msg.decode_json, "x", LOG, drops=drops) is None
    assert drops.snapshot() == {"k": {"error": 1}, "learnfly/x": {"error": 1}}


def test_flood_of_5000_bad_frames_logs_a_few_lines(caplog):
    """5,000 bad frames of five kinds in 2 s (of the limiter's clock): one line per key and
    reason per second, each with the count since the last."""
    clock = FakeClock()
    drops = Drops(clock=clock)
    kinds = [BAD_MOCAP[k][0] for k in ("capture_time_inf", "far_future", "short", "valid_7")]
    kinds.append(struct.pack("<BB", 2, 1) + bytes(10))  # wrong size
    caplog.set_level(logging.WARNING, logger=LOG.name)
    for k in range(5000):
        clock.t = k * 2.0 / 5000
        assert msg.receive(Sample(kinds[k % 5]), msg.decode_mocap, "mocap", LOG, now=10.0,
                           drops=drops) is None
    lines = [r.getMessage() for r in caplog.records]
    assert drops.total == 5000 and len(lines) == 6  # 3 reasons x 2 s
    assert drops.snapshot()["learnfly/mocap/antx/pose"] == {
        "range": 2000, "future": 1000, "decode": 2000}
    assert lines[0].startswith("dropped 1 range message(s) on learnfly/mocap/antx/pose (1 in "
                               "all): mocap.pose: capture_time = (inf,)")
    assert lines[3].startswith("dropped 1000 range message(s) on learnfly/mocap/antx/pose "
                               "(1001 in all)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_zenoh_flood_is_counted_and_rate_limited(caplog):
    """5,000 bad frames over a real Zenoh session on loopback: every one is counted, at most
    a line per reason per wall second is logged, the callback never raises."""
    import zenoh

    from learnfly.transport import open_session

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    box = [Drops()]  # the probe's drops, then the flood's
    caplog.set_level(logging.WARNING, logger=LOG.name)
    hub = open_session(listen=[endpoint])
    try:
        sub = hub.declare_subscriber(
            "learnfly/mocap/antx/pose",
            lambda s: msg.receive(s, msg.decode_mocap, "mocap", LOG, now=10.0, drops=box[0]))
        peer = open_session(connect=[endpoint])
        try:  # BLOCK: a loaded receiver slows the sender down instead of losing frames
            pub = peer.declare_publisher("learnfly/mocap/antx/pose",
                                         congestion_control=zenoh.CongestionControl.BLOCK)
            deadline = time.monotonic() + 30.0  # the subscription has propagated once a
            while box[0].total == 0 and time.monotonic() < deadline:  # probe arrives
                pub.put(BAD_MOCAP["far_future"][0])
                time.sleep(0.02)
            assert box[0].total > 0, "the subscription never came up"
            time.sleep(0.2)  # late probes in flight are counted in the probe's Drops
            box[0] = drops = Drops()
            caplog.clear()
            t0 = time.monotonic()
            for k in range(5000):
                pub.put(BAD_MOCAP["capture_time_inf" if k % 2 else "far_future"][0])
            deadline = time.monotonic() + 60.0
            while drops.total < 5000 and time.monotonic() < deadline:
                time.sleep(0.05)
            elapsed = time.monotonic() - t0
        finally:
            peer.close()
        sub.undeclare()
    finally:
        hub.close()
    counts = drops.snapshot()["learnfly/mocap/antx/pose"]
    assert counts == {"range": 2500, "future": 2500}
    lines = [r for r in caplog.records if r.name == LOG.name]
    assert len(lines) <= 2 * (1 + math.ceil(elapsed)), (len(lines), elapsed)
    print(f"zenoh flood: 5000 frames in {elapsed:.2f} s, {len(lines)} log lines")

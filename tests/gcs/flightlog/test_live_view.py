"""The live view (``gcs fly --live PORT``): an independent WebSocket client speaking the
Foxglove protocol subscribes during a real in-process flight and gets every channel of the
MCAP with the same schema, the poses at the rates of the arena (truth 250 Hz, mocap 100 Hz,
in sim time) equal to the logged ones, the sim time (Time capability) and the PX4
parameters (Parameters capability)."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from gcs.cli import main as gcs_main
from tests.gcs.flightlog.ws_client import LiveClient, protobuf_class
from tests.ports import free_port

REPO = Path(__file__).resolve().parents[3]
POSES = {"/world/antx/truth": 250.0, "/mocap/antx/pose": 100.0}  # Hz of sim time
# what the client subscribes to (a Foxglove panel set: poses, set-points, status, markers)
WATCHED = {*POSES, "/fcc/antx/setpoint", "/fcc/antx/status", "/fcu/antx/telemetry",
           "/iteration", "/events"}
SPEED = 4.0  # sim s per wall s: the in-process flight is paced by the live view


def _mcap(path: Path):
    """topic -> (schema name, encoding, [(log_time, payload)])."""
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            name = schema.name if schema else ""
            out.setdefault(channel.topic, (name, channel.message_encoding, []))[2].append(
                (message.log_time, message.data))
    return out


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = tmp_path_factory.mktemp("live")
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 1
    mission = d / "one.yaml"
    mission.write_text(yaml.safe_dump(data))
    port = free_port(socket.SOCK_STREAM)
    client = LiveClient(port, params=["antx/MPC_XY_P", "antx/NOPE"], topics=WATCHED).start()
    t0 = time.monotonic()
    rc = gcs_main(["fly", str(mission), "--inprocess", "--out", str(d / "run"),
                   "--live", str(port), "--speed", str(SPEED)])
    wall = time.monotonic() - t0
    got = client.stop()
    assert rc == 0 and got.error is None, got.error
    return got, _mcap(d / "run" / "run.mcap"), d / "run" / "run.mcap", wall


def test_every_channel_is_served_with_the_logs_schema(flown):
    got, log, _, _ = flown
    assert got.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
    caps = set(got.server_info["capabilities"])
    assert {"time", "parameters"} <= caps, caps
    served = {c["topic"]: (c["schemaName"], c["encoding"]) for c in got.channels.values()}
    assert served == {t: (name, enc) for t, (name, enc, _) in log.items()}
    # every watched channel reached it (a channel is advertised at its first message,
    # which goes out before any client can have subscribed: the first is missed)
    assert set(got.messages) == WATCHED


def test_poses_arrive_at_the_arena_rates_equal_to_the_log(flown):
    got, log, _, flight_wall = flown
    report = []
    for topic, msgs in sorted(got.messages.items()):
        t = [m[0] for m in msgs]
        wall = msgs[-1][2] - msgs[0][2]
        sim = (t[-1] - t[0]) / 1e9
        rates = (f"{(len(msgs) - 1) / wall:.0f}/s wall, {(len(msgs) - 1) / sim:.1f}/s sim"
                 if len(msgs) > 1 and sim > 0 and wall > 0 else "-")
        report.append(f"{topic}: {len(msgs)} msgs, {rates}")
    sim_s = max(lt for _, _, m in log.values() for lt, _ in m) / 1e9
    print("\n".join([f"live view, messages per second per channel ({sim_s:.1f} s sim in "
                      f"{flight_wall:.1f} s wall, --speed {SPEED:g}):"] + report))
    truth = got.messages["/world/antx/truth"]
    paced = (truth[-1][0] - truth[0][0]) / 1e9 / (truth[-1][2] - truth[0][2])
    # sim s per wall s as it arrived: never faster than --speed (the live view paces the
    # in-process flight); slower only when the host is busy (2.2 seen under a full suite)
    assert 0.5 < paced <= 1.3 * SPEED
    for topic, rate in POSES.items():
        msgs = got.messages[topic]
        cls = protobuf_class(got.topic_channel(topic))
        t0, t1 = msgs[0][0], msgs[-1][0]
        assert (t1 - t0) / 1e9 > 15.0  # (almost) the whole flight was seen live
        in_window = [(lt, data) for lt, data in log[topic][2] if t0 <= lt <= t1]
        assert [(lt, data) for lt, data, _ in msgs] == in_window  # none lost, byte for byte
        sim_rate = (len(msgs) - 1) / ((t1 - t0) / 1e9)
        assert sim_rate == pytest.approx(rate, rel=0.02), (topic, sim_rate)
        assert all(cls.FromString(p).frame_id == "ned" for _, p, _ in msgs)
        downs = [cls.FromString(p).pose.position.z for _, p, _ in msgs]
        assert min(downs) < -1.5 < -0.1 < max(downs)  # it took off to 2 m and landed


def test_sim_time_is_broadcast(flown):
    got, log, _, _ = flown
    times = got.times
    assert times == sorted(times) and len(times) > 100
    last_logged = max(lt for _, _, m in log.values() for lt, _ in m)
    assert 0 <= last_logged - times[-1] <= 10_000_000  # within the 10 ms period
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert min(gaps) >= 10_000_000 - 1  # throttled to one per 10 ms of sim time


def test_px4_parameters_are_offered(flown):
    from gcs.flightlog import read_log

    got, _, path, _ = flown
    snap = read_log(path).topics["/provenance"].messages[0]["vehicles"]["antx"]["px4_params"]
    params = {p["name"]: p["value"] for p in got.parameters}
    assert params == {"antx/MPC_XY_P": pytest.approx(snap["MPC_XY_P"])}


def test_live_refuses_a_port_in_use(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        rc = gcs_main(["fly", str(REPO / "missions" / "eight_antx_silc.yaml"), "--inprocess",
                       "--out", str(tmp_path / "run"), "--live", str(port)])
    err = capsys.readouterr().err
    assert rc == 2 and f"--live {port}: cannot serve" in err, err
    assert "Traceback" not in err


def test_live_rejects_a_bad_port(capsys):
    with pytest.raises(SystemExit) as e:
        gcs_main(["fly", "x.yaml", "--live", "70000"])
    assert e.value.code == 2 and "not a TCP port" in capsys.readouterr().err


def _panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def test_the_shipped_layout_names_only_what_a_run_logs(flown):
    """layouts/learnfly.json: every panel configured, every topic and field it plots exists
    in the run's log (the 3D scene: arena box, reference and per-trial paths)."""
    import json
    import re

    from gcs.flightlog import read_log

    _, log, path, _ = flown
    layout = json.loads((REPO / "layouts" / "learnfly.json").read_text())
    assert sorted(_panels(layout["layout"])) == sorted(layout["configById"])
    cfg = layout["configById"]
    topics = set(cfg["3D!arena"]["topics"]) | {cfg["RosOut!events"]["topicToRender"],
                                                cfg["RawMessages!status"]["topicPath"]}
    plotted = [p["value"] for k, c in cfg.items() if k.startswith("Plot!") for p in c["paths"]]
    topics |= {re.match(r"(/[^.{\[]+)", v)[1] for v in plotted}
    assert topics <= set(log), topics - set(log)
    assert {log[t][0] for t in ("/scene/arena", "/scene/paths")} == {"foxglove.SceneUpdate"}
    data = read_log(path)
    stop = [m for m in data["/iteration"].messages if m["phase"] == "stop"]
    assert stop and all("e_pos" in m for m in stop)
    assert len(data["/fcc/antx/setpoint"].messages[0]["position"]) == 3
    (arena,) = data["/scene/arena"].messages
    assert len(arena["entities"][0]["lines"][0]["points"]) == 24  # 12 edges
    ids = [e["id"] for m in data["/scene/paths"].messages for e in m["entities"]]
    assert ids == ["reference", "trial_0"]
    strip = data["/scene/paths"].messages[0]["entities"][1]["lines"][0]["points"]
    assert len(strip) == len(stop[0]["Y_j"])
    assert [strip[0]["x"], strip[0]["y"]] == pytest.approx(stop[0]["Y_j"][0])


def test_live_flag_on_fly_and_up():
    from gcs.cli import build_parser

    p = build_parser()
    assert p.parse_args(["up", "--live"]).live == 8765
    assert p.parse_args(["up", "--live", "9000"]).live == 9000
    assert p.parse_args(["up"]).live is None
    assert p.parse_args(["fly", "m.yaml", "--live"]).live == 8765
    assert p.parse_args(["fly", "m.yaml", "--live", "0"]).live == 0

"""The session's pieces: provenance, the Zenoh node's telemetry channel, the one NavState
mode vocabulary on the Zenoh link, and the shifted log of a multi-phase mission."""

from types import SimpleNamespace

from gcs.arena import load_arena
from gcs.links import LinkOptions
from gcs.logwire import ShiftedLog
from gcs.process import GcsNode, ZenohLink
from gcs.session import Session
from learnfly.messages import encode_json
from learnfly.records import SetpointRecord


class _Sample:
    def __init__(self, raw: bytes):
        self.payload = SimpleNamespace(to_bytes=lambda: raw)


class _Log:
    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *a, **kw: self.calls.append((name, a, kw)) or True


def test_session_writes_provenance_once_and_closes_on_errors(tmp_path):
    from gcs.flightlog import read_log

    try:
        with Session("t", str(tmp_path), tmp_path / "run", LinkOptions(), {"seed": 0}) as s:
            s.record_provenance("missions/eight_antx_silc.yaml", [("antx", None)])
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    log = read_log(tmp_path / "run" / "run.mcap")
    assert log.complete
    (rec,) = log.topics["/provenance"].messages
    assert rec["vehicles"]["antx"]["profile"] == "base" and rec["run"]["link"] == "inprocess"


def test_gcs_node_logs_fcu_telemetry_and_survives_bad_messages():
    log = _Log()
    node = GcsNode(load_arena("flyart"), "antx", flightlog=log)
    body = {"position": [0, 0, -2], "velocity": [0, 0, 0], "quaternion": [1, 0, 0, 0],
            "q_sp": [1, 0, 0, 0], "thrust_sp": 0.5, "rates_sp": [0, 0, 0],
            "mode": "AUTO_LOITER", "armed": True, "landed": False, "landed_state": "IN_AIR"}
    node._on_telemetry(_Sample(encode_json(3.25, body)))
    node._on_telemetry(_Sample(b"not json"))
    node._on_telemetry(_Sample(encode_json(None, body)))
    assert [c[0] for c in log.calls] == ["log_telemetry"]
    name, (veh, t, data), _ = log.calls[0]
    assert (veh, t) == ("antx", 3.25) and data == body
    assert node.telemetry_count == 1


def test_zenoh_link_reports_navstate_names():
    node = SimpleNamespace(status={"fcu_mode": "AUTO_LOITER", "controller": "mrac"})
    link = ZenohLink(node)
    assert link.mode() == "AUTO_LOITER" and link.controller() == "mrac"
    node.status["fcu_mode"] = "HOLD"  # not a NavState name: passed on as it is, never remapped
    assert link.mode() == "HOLD"
    node.status["fcu_mode"] = "OFFBOARD"
    assert link.mode() == "OFFBOARD"


def test_shifted_log_shifts_every_time_stamp():
    log = _Log()
    sh = ShiftedLog(log, 100.0)
    sh.log_setpoint("antx", SetpointRecord(1.0, 0, 3, (0.0, 0.0, -2.0)))
    sh.log_status("antx", 2.0, {})
    sh.log_telemetry("antx", 3.0, {})
    sh.log_mocap("antx", 4.0, [0, 0, 0], [1, 0, 0, 0], True, t_publish=4.5)
    assert log.calls[0][1][1].t == 101.0
    assert log.calls[1][1][1] == 102.0 and log.calls[2][1][1] == 103.0
    assert log.calls[3][1][1] == 104.0 and log.calls[3][2]["t_publish"] == 104.5


def test_a_run_directory_with_a_log_is_refused_not_overwritten(tmp_path, capsys):
    from gcs import session
    from gcs.links import LinkOptions

    (tmp_path / "run.mcap").write_bytes(b"an earlier run")
    from pathlib import Path

    mission = Path(__file__).resolve().parents[3] / "missions" / "eight_antx_silc.yaml"
    code = session.fly(str(mission), LinkOptions(), out=str(tmp_path))
    assert code == 2
    assert "already holds a run's log" in capsys.readouterr().err
    assert (tmp_path / "run.mcap").read_bytes() == b"an earlier run"

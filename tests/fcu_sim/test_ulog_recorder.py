"""The onboard ULog log (fcu_sim/ulog.py, fcu_sim/ulog_recorder.py), read back with pyulog
(an independent ULog parser, the one PX4's Flight Review uses): one file per arming, the
topics at their intervals in sim time, the values the simulation had, the parameters, the
status texts; the size bounds."""

from __future__ import annotations

import time

import numpy as np
import pytest
from pyulog import ULog

from fcu_sim.harness import Simulation
from fcu_sim.ulog import Topic
from fcu_sim.ulog_recorder import TOPICS, FlightRecorder, erase_logs, list_logs


def _fly(tmp_path, seconds: float = 8.0, **kw):
    sim = Simulation.create("antx", seed=1)
    rec = FlightRecorder(tmp_path / "log", **kw)
    sim.add_task(0.004, lambda s, t: rec.update(s, t, time.time()), "recorder")
    sim.run(1.0)  # disarmed: nothing is written
    assert list_logs(tmp_path / "log") == []
    sim.arm()
    t_arm = sim.t
    sim.takeoff(2.0)
    sim.run(seconds)
    return sim, rec, t_arm


def test_one_flight_is_one_ulog_that_pyulog_reads_with_the_simulated_values(tmp_path):
    sim, rec, t_arm = _fly(tmp_path)
    truth = sim.truth
    rec.text(sim.t, 4, "a warning")
    sim.run(0.1)
    rec.close()
    logs = list_logs(tmp_path / "log")
    assert len(logs) == 1 and logs[0].path.suffix == ".ulg"
    u = ULog(str(logs[0].path))
    assert not u.file_corruption
    assert u.msg_info_dict["sys_name"] == "fcu-sim"
    data = {d.name: d.data for d in u.data_list}
    assert set(data) == {t.name for t in TOPICS}
    span = sim.t - t_arm
    for topic in TOPICS:
        n = len(data[topic.name]["timestamp"])
        # one sample per interval from arming: +1 for the first, the last may be due or not
        assert abs(n - (span / topic.interval + 1)) <= 1, (topic.name, n, span)
        dt = np.diff(data[topic.name]["timestamp"]) * 1e-6
        np.testing.assert_allclose(dt, topic.interval, atol=0.0041)  # one 4 ms I/O tick
    gt = data["vehicle_local_position_groundtruth"]
    # the last ground-truth sample is at most 0.1 s old: hovering, within 2 cm of now
    np.testing.assert_allclose([gt["x"][-1], gt["y"][-1], gt["z"][-1]], truth.position,
                               atol=0.02)
    assert data["vehicle_status"]["arming_state"][-1] == 2
    q = np.array([data["vehicle_attitude"][f"q[{k}]"] for k in range(4)])
    np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-5)
    out = data["actuator_outputs"]
    assert np.all(out["noutputs"] == 4)
    assert 1000 < out["output[0]"][-1] < 2000 and out["output[4]"][-1] == 0
    assert u.initial_parameters["MPC_XY_P"] == pytest.approx(sim.params["MPC_XY_P"])
    assert len(u.initial_parameters) == len(sim.params.names)
    assert [m.message for m in u.logged_messages] == ["a warning"]
    assert u.logged_messages[0].log_level == ord("4")


def test_each_arming_starts_a_new_file_and_disarm_closes_it(tmp_path):
    sim, rec, _ = _fly(tmp_path, seconds=1.0)
    sim.disarm(force=True)
    sim.run(0.1)
    assert not rec.recording
    size = list_logs(tmp_path / "log")[0].size
    sim.run(1.0)
    assert list_logs(tmp_path / "log")[0].size == size  # nothing more written disarmed
    sim.arm()
    sim.run(1.0)
    rec.close()
    logs = list_logs(tmp_path / "log")
    assert len(logs) == 2 and rec.files_written == 2
    for log in logs:
        assert not ULog(str(log.path)).file_corruption
    assert erase_logs(tmp_path / "log") == 2 and list_logs(tmp_path / "log") == []


def test_a_file_stops_at_its_size_limit_and_old_files_make_room(tmp_path):
    limit = 20_000
    sim, rec, _ = _fly(tmp_path, seconds=20.0, max_file_bytes=limit,
                       max_dir_bytes=2 * limit + 5_000)
    rec.close()
    (log,) = list_logs(tmp_path / "log")
    assert limit < log.size < limit + 200  # one tick of messages past the limit, then none
    u = ULog(str(log.path))
    assert u.logged_messages[-1].message.startswith("log size limit reached")
    for _ in range(3):
        sim.disarm(force=True)
        sim.run(0.1)
        sim.arm()
        sim.run(8.0)
    rec.close()
    logs = list_logs(tmp_path / "log")
    assert rec.files_written == 4 and len(logs) == 2  # the two oldest were deleted
    assert sum(f.size for f in logs) <= 2 * limit + 5_000


def test_a_topic_needs_timestamp_first_and_ulog_types():
    with pytest.raises(ValueError, match="first field must be uint64_t timestamp"):
        Topic("x", (("float", "a"),), 0.1)
    with pytest.raises(ValueError, match="not a ULog basic type"):
        Topic("x", (("uint64_t", "timestamp"), ("float32", "a")), 0.1)

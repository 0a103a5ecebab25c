"""The MAVLink log protocol of a real ``fcu-sim`` serving its ULog files (one per arming),
checked as PX4 v1.14's ``mavlink_log_handler.cpp`` answers: with raw pymavlink (list,
partial and past-the-end data requests, unknown ids ignored, end, erase) and with MAVSDK
4.1's LogFiles plugin (get_entries, download_log_file), the download parsed by pyulog."""

from __future__ import annotations

import threading
import time

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.log_files import LogFiles, LogFilesError, LogFilesResult
from pyulog import ULog

from tests.fcu_sim.mavlink.mav import Client, wait_for

INSTANCE = 72


def _boot_ms(c: Client) -> int:
    return c.recv("SYSTEM_TIME", 5.0).time_boot_ms


def _arm_for(c: Client, seconds: float) -> None:
    """Arm on the ground (waiting until the pre-arm checks pass), stay armed ``seconds``
    of sim time, disarm."""
    assert wait_for(lambda: getattr(c.command(400, 1), "result", None) == 0, 20.0), \
        "arming refused"
    t0 = _boot_ms(c)
    assert wait_for(lambda: _boot_ms(c) - t0 >= seconds * 1e3, 30.0)
    assert c.command(400, 0).result == 0


def _entries(c: Client, start: int = 0, end: int = 0xFFFF) -> list:
    c.drain()
    c.mav.log_request_list_send(c.sysid, 1, start, end)
    first = c.recv("LOG_ENTRY", 5.0)
    assert first is not None, "no LOG_ENTRY"
    out = [first]
    while first.num_logs and out[-1].id < first.last_log_num:
        out.append(c.recv("LOG_ENTRY", 5.0))
    return out


def _data(c: Client, log_id: int, ofs: int, count: int) -> list:
    """LOG_DATA of one request until a short chunk or ``count`` bytes."""
    c.mav.log_request_data_send(c.sysid, 1, log_id, ofs, count)
    got, n = [], 0
    while True:
        m = c.recv("LOG_DATA", 5.0)
        assert m is not None, f"LOG_DATA stopped after {n} bytes"
        got.append(m)
        n += m.count
        if m.count < 90 or n >= count:
            return got


def _bytes(chunks) -> bytes:
    return b"".join(bytes(m.data[:m.count]) for m in chunks)


def test_raw_pymavlink_list_partial_data_unknown_ids_end_and_erase(fcu_sim, tmp_path):
    log_dir = tmp_path / "log"
    sim = fcu_sim(INSTANCE, "--speed", "4", "--no-zenoh", "--no-gcs-link",
                  "--log-dir", str(log_dir))
    c = Client(INSTANCE, port=sim.ports.api)
    try:
        (empty,) = _entries(c)  # PX4 with no logs: one LOG_ENTRY, every field 0
        assert (empty.id, empty.num_logs, empty.last_log_num, empty.size,
                empty.time_utc) == (0, 0, 0, 0, 0)
        _arm_for(c, 2.0)
        _arm_for(c, 3.0)
        files = sorted(log_dir.glob("*/*.ulg"))
        assert len(files) == 2, (files, list(log_dir.rglob("*")))
        entries = _entries(c)
        assert [(e.id, e.num_logs, e.last_log_num) for e in entries] == [(0, 2, 1), (1, 2, 1)]
        for e, f in zip(entries, files, strict=True):
            assert e.size == f.stat().st_size and e.time_utc == int(f.stat().st_mtime)
        assert entries[1].size > entries[0].size  # 3 s against 2 s armed
        (one,) = _entries(c, 1, 1)  # a range: only that entry
        assert one.id == 1
        raw = files[1].read_bytes()
        part = _data(c, 1, 100, 200)  # 90-byte chunks, the last one short
        assert [(m.id, m.ofs, m.count) for m in part] == [(1, 100, 90), (1, 190, 90),
                                                           (1, 280, 20)]
        assert _bytes(part) == raw[100:300]
        (end,) = _data(c, 1, len(raw), 90)  # at the end: one LOG_DATA with count 0
        assert (end.ofs, end.count) == (len(raw), 0)
        # an id that is not in the list is ignored (PX4: no reply): the next LOG_DATA is the
        # answer to the request sent after it (UDP on loopback keeps the order)
        c.mav.log_request_data_send(c.sysid, 1, 2, 0, 90)
        c.mav.log_request_data_send(c.sysid, 1, 7, 0, 90)
        (first,) = _data(c, 0, 30, 10)
        assert (first.id, first.ofs, first.count) == (0, 30, 10)
        whole = _bytes(_data(c, 1, 0, 0xFFFFFFFF))
        assert whole == raw
        path = tmp_path / "down.ulg"
        path.write_bytes(whole)
        assert not ULog(str(path)).file_corruption
        # after LOG_REQUEST_END the list is gone: data requests are ignored until a new list
        c.mav.log_request_end_send(c.sysid, 1)
        c.mav.log_request_data_send(c.sysid, 1, 0, 0, 90)
        _entries(c)
        (after,) = _data(c, 0, 45, 5)
        assert (after.ofs, after.count) == (45, 5)
        c.mav.log_erase_send(c.sysid, 1)
        (gone,) = _entries(c)
        assert gone.num_logs == 0 and list(log_dir.glob("*/*.ulg")) == []
    finally:
        c.close()


def test_mavsdk_log_files_lists_and_downloads_the_flight_log(fcu_sim, tmp_path):
    log_dir = tmp_path / "log"
    sim = fcu_sim(INSTANCE + 1, "--speed", "4", "--no-zenoh", "--no-gcs-link",
                  "--log-dir", str(log_dir))
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.ports.api}")
        system = mavsdk.first_autopilot(20.0)
        assert system is not None
        action, logs = Action(system), LogFiles(system)
        # PX4's empty answer is what MAVSDK reads as "no logs"
        with pytest.raises(LogFilesError, match="NO_LOGFILES"):
            logs.get_entries()
        assert wait_for(lambda: _try(action.arm), 20.0), "arming refused"
        start = time.monotonic()
        # armed for at most 8 s of sim time (below COM_DISARM_PRFLT's 10 s auto-disarm)
        assert wait_for(lambda: time.monotonic() - start > 2.0, 5.0)
        action.disarm()
        (entry,) = logs.get_entries()
        (f,) = log_dir.glob("*/*.ulg")
        assert entry.id == 0 and entry.size_bytes == f.stat().st_size
        done = threading.Event()
        result = {}

        def progress(res, data, _ud):
            result["last"] = (res, data.progress)
            if res != LogFilesResult.NEXT:
                done.set()

        out = tmp_path / "mavsdk.ulg"
        logs.download_log_file_async(entry, str(out), progress)
        assert done.wait(60.0), result
        assert result["last"][0] == LogFilesResult.SUCCESS, result
        assert out.read_bytes() == f.read_bytes()
        u = ULog(str(out))
        assert not u.file_corruption
        assert len(u.get_dataset("vehicle_local_position").data["timestamp"]) >= 2
    finally:
        del mavsdk


def _try(fn) -> bool:
    try:
        fn()
        return True
    except Exception:  # noqa: BLE001 -- MAVSDK raises ActionError while pre-arm fails
        return False

"""Debug services of a real ``fcu-sim`` over UDP, with pymavlink's own clients: MAVLink FTP
(``pymavlink.mavftp.MAVFTP``, the engine of MAVProxy's ``ftp`` module) lists the virtual file
system and reads the parameter metadata that COMPONENT_METADATA points to (CRCs checked);
writes are refused; AVAILABLE_MODES / CURRENT_MODE (standard modes); the log protocol
answers "no logs"."""

from __future__ import annotations

import json
import os
import zlib

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import development as dev  # noqa: E402
from pymavlink.mavftp import MAVFTP  # noqa: E402

from fcu_sim.mavlink.extra_messages import register_component_metadata  # noqa: E402
from learnfly.px4 import DECLARATIONS, NavState  # noqa: E402
from tests.fcu_sim.mavlink.mav import Client  # noqa: E402

INSTANCE = 87


@pytest.mark.timeout(90)
def test_ftp_list_read_component_metadata_modes_and_logs(fcu_sim):
    sim = fcu_sim(INSTANCE, "--no-zenoh", "--speed", "2")
    register_component_metadata(dev)
    c = Client(INSTANCE, port=sim.ports.gcs, dialect="development")
    try:
        ack = c.command(520)  # REQUEST_AUTOPILOT_CAPABILITIES: the FTP bit
        av = c.recv("AUTOPILOT_VERSION", 5.0)
        assert ack.result == 0 and av.capabilities & dev.MAV_PROTOCOL_CAPABILITY_FTP
        ftp = MAVFTP(c.conn, c.sysid, 1)
        ret = ftp.cmd_list(["/"])
        assert ret.return_code == 0
        assert {e.name for e in ftp.list_result} == {"etc", "fs"}
        ftp.cmd_list(["/etc/extras"])
        listing = {e.name: e.size_b for e in ftp.list_result}
        assert set(listing) == {"component_general.json", "parameters.json"}, listing

        ack = c.command(512, 397)  # REQUEST_MESSAGE COMPONENT_METADATA
        meta = c.recv("COMPONENT_METADATA", 5.0)
        assert ack.result == 0 and meta is not None
        uri = meta.uri.decode() if isinstance(meta.uri, bytes) else meta.uri
        assert uri.rstrip("\0") == "mftp://etc/extras/component_general.json"
        general = ftp.read("/etc/extras/component_general.json",
                           listing["component_general.json"])
        assert general is not None and zlib.crc32(general) == meta.file_crc
        types = json.loads(general)["metadataTypes"]
        assert types[0]["type"] == 1  # COMP_METADATA_TYPE_PARAMETER
        params = ftp.read(types[0]["uri"].removeprefix("mftp:/"), listing["parameters.json"])
        assert params is not None and len(params) == listing["parameters.json"]
        assert zlib.crc32(params) == types[0]["fileCrc"]
        doc = json.loads(params)
        by_name = {p["name"]: p for p in doc["parameters"]}
        assert set(by_name) == set(DECLARATIONS)
        assert by_name["MPC_XY_P"]["default"] == pytest.approx(0.95)
        assert by_name["GF_ACTION"]["type"] == "Int32" and by_name["GF_ACTION"]["max"] == 5
        print(f"MAVLink FTP: read {len(params)} bytes of parameter metadata "
              f"({len(by_name)} parameters)")
        assert ftp.cmd_rm(["/etc/extras/parameters.json"]).return_code != 0  # read-only

        ack = c.command(512, 435, 0)  # every AVAILABLE_MODES
        assert ack.result == 0
        seen = {}
        while len(seen) < 12:
            m = c.recv("AVAILABLE_MODES", 3.0)
            assert m is not None, seen
            seen[m.mode_index] = m
        names = {m.mode_name.rstrip("\0") if isinstance(m.mode_name, str)
                 else m.mode_name.decode().rstrip("\0"): m for m in seen.values()}
        assert names["Position"].standard_mode == 1 and names["Orbit"].standard_mode == 2
        assert names["Hold"].custom_mode == NavState.AUTO_LOITER.custom_mode
        cur = c.recv("CURRENT_MODE", 5.0)
        assert cur is not None and cur.custom_mode == NavState.AUTO_LOITER.custom_mode

        c.mav.log_request_list_send(c.sysid, 1, 0, 0xFFFF)
        entry = c.recv("LOG_ENTRY", 5.0)
        assert entry is not None and entry.num_logs == 0
    finally:
        c.close()

"""MAVLink FTP, read-only, as PX4's ``MavlinkFTP`` answers it (FILE_TRANSFER_PROTOCOL).

Served: ListDirectory, OpenFileRO, ReadFile, BurstReadFile, CalcFileCRC32,
TerminateSession, ResetSessions; every write operation is NAKed FileProtected, unknown
ones UnknownCommand, ArduPilot's ``@PARAM`` paths FileNotFound (so MAVProxy falls back to
the parameter protocol at once). The file system is virtual and built on demand from the
vehicle's state (:func:`files`):

* ``/etc/extras/component_general.json``: the COMPONENT_METADATA "general" file, which
  points to the parameter metadata;
* ``/etc/extras/parameters.json``: every parameter with type, default, range, unit and
  description (MAVLink's parameter-metadata schema, as QGroundControl reads it);
* ``/fs/microsd/params.txt``: the current parameter values, one ``NAME<TAB>value`` a line;
* ``/fs/microsd/log/events.txt``: the endpoint's event log of this run.

The payload layout (12-byte header, then data) is MAVLink's: seq uint16, session uint8,
opcode uint8, size uint8, req_opcode uint8, burst_complete uint8, padding, offset uint32.
"""

from __future__ import annotations

import json
import struct
import zlib
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from learnfly.px4 import DECLARATIONS

if TYPE_CHECKING:
    from fcu_sim.mavlink.endpoint import Endpoint, Out

HEADER = struct.Struct("<HBBBBBxI")
DATA_MAX = 239
PAYLOAD_LEN = 251
OP_TERMINATE, OP_RESET, OP_LIST, OP_OPEN_RO, OP_READ = 1, 2, 3, 4, 5
OP_CRC32, OP_BURST, OP_ACK, OP_NAK = 14, 15, 128, 129
WRITE_OPS = {6, 7, 8, 9, 10, 11, 12, 13}  # create, write, remove, mkdir, rmdir, open-wo...
ERR_FAIL, ERR_INVALID_SESSION, ERR_NO_SESSIONS, ERR_EOF = 1, 4, 5, 6
ERR_UNKNOWN, ERR_PROTECTED, ERR_NOT_FOUND = 7, 9, 10
MAX_SESSIONS = 3  # PX4 kMaxSession
BURST_MAX_PACKETS = 64  # chunks per BurstReadFile request (the client asks again for more)
GENERAL_URI = "mftp://etc/extras/component_general.json"
PARAMS_PATH = "/etc/extras/parameters.json"


def parameter_metadata() -> bytes:
    """The parameter metadata JSON (MAVLink ``parameter.schema.json``, version 1)."""
    params = []
    for d in DECLARATIONS.values():
        params.append({"name": d.name, "type": "Int32" if d.kind == "INT32" else "Float",
                       "default": int(d.default) if d.kind == "INT32" else d.default,
                       "min": d.min, "max": d.max,
                       "units": "" if d.unit in ("-", "enum", "bitmask") else d.unit,
                       "shortDesc": d.meaning, "group": d.name.split("_")[0]})
    return json.dumps({"version": 1, "parameters": params}, indent=1).encode()


def general_metadata(params_json: bytes) -> bytes:
    """The "general" component metadata: which metadata files exist and their CRC."""
    return json.dumps({"version": 1, "vendorName": "learnfly", "modelName": "fcu-sim",
                       "firmwareVersion": "v1.14.0 (emulated)", "metadataTypes": [
                           {"type": 1, "uri": "mftp:/" + PARAMS_PATH,
                            "fileCrc": zlib.crc32(params_json)}]}, indent=1).encode()


def files(ep: Endpoint) -> dict[str, bytes]:
    """The virtual file system, path -> content (built from the current state)."""
    pj = parameter_metadata()
    store = ep.sim.params
    return {
        "/etc/extras/component_general.json": general_metadata(pj),
        PARAMS_PATH: pj,
        "/fs/microsd/params.txt": "".join(f"{n}\t{store[n]:g}\n" for n in store.names).encode(),
        "/fs/microsd/log/events.txt": "".join(e + "\n" for e in ep.events).encode(),
    }


class FtpServer:
    """Open read sessions (session id -> file content)."""

    def __init__(self):
        self.sessions: dict[int, bytes] = {}

    def handle(self, ep: Endpoint, payload: bytes) -> list[bytes]:
        """Reply payloads (251 bytes each) for one request payload."""
        if len(payload) < HEADER.size:
            return []
        seq, session, op, size, _, _, offset = HEADER.unpack_from(payload)
        data = payload[HEADER.size:HEADER.size + min(size, DATA_MAX)]
        head = (seq, session, op, offset)
        if op in (OP_ACK, OP_NAK):
            return []
        if op == OP_RESET:
            self.sessions.clear()
            return [_ack(head)]
        if op == OP_TERMINATE:
            self.sessions.pop(session, None)
            return [_ack(head)]
        if op in WRITE_OPS:
            return [_nak(head, ERR_PROTECTED)]
        path = _path(data)
        if op == OP_LIST:
            return [self._list(ep, head, path)]
        if op == OP_OPEN_RO:
            content = files(ep).get(path)
            if content is None:
                return [_nak(head, ERR_NOT_FOUND)]
            if len(self.sessions) >= MAX_SESSIONS:
                return [_nak(head, ERR_NO_SESSIONS)]
            sid = next(k for k in range(MAX_SESSIONS) if k not in self.sessions)
            self.sessions[sid] = content
            return [_ack((seq, sid, op, 0), struct.pack("<I", len(content)))]
        if op == OP_CRC32:
            content = files(ep).get(path)
            if content is None:
                return [_nak(head, ERR_NOT_FOUND)]
            return [_ack(head, struct.pack("<I", zlib.crc32(content)))]
        if op in (OP_READ, OP_BURST):
            content = self.sessions.get(session)
            if content is None:
                return [_nak(head, ERR_INVALID_SESSION)]
            if offset >= len(content):
                return [_nak(head, ERR_EOF)]
            if op == OP_READ:
                return [_ack(head, content[offset:offset + min(size or DATA_MAX, DATA_MAX)])]
            return self._burst(head, content, size if 0 < size <= DATA_MAX else DATA_MAX)
        return [_nak(head, ERR_UNKNOWN)]

    def _list(self, ep: Endpoint, head, path: str) -> bytes:
        """Entries below ``path`` from index ``offset``: "F<name>\\t<size>\\0", "D<name>\\0"."""
        prefix = path.rstrip("/") + "/"
        entries: dict[str, str] = {}
        for p, content in files(ep).items():
            if not p.startswith(prefix):
                continue
            first, _, rest = p[len(prefix):].partition("/")
            entries[first] = f"D{first}" if rest else f"F{first}\t{len(content)}"
        if not entries and prefix != "/":
            return _nak(head, ERR_NOT_FOUND)
        listing = [entries[k] for k in sorted(entries)][head[3]:]
        if not listing:
            return _nak(head, ERR_EOF)
        out = b""
        for e in listing:
            b = e.encode() + b"\0"
            if len(out) + len(b) > DATA_MAX:
                break
            out += b
        return _ack(head, out)

    @staticmethod
    def _burst(head, content: bytes, chunk_size: int) -> list[bytes]:
        seq, session, op, offset = head
        out = []
        for k in range(BURST_MAX_PACKETS):
            chunk = content[offset:offset + chunk_size]
            last = offset + len(chunk) >= len(content) or k == BURST_MAX_PACKETS - 1
            out.append(_ack((seq + k, session, op, offset), chunk, burst_complete=last))
            offset += len(chunk)
            if last:
                break
        return out


def _path(data: bytes) -> str:
    return data.split(b"\0", 1)[0].decode("utf-8", errors="replace") or "/"


def _reply(head, opcode: int, data: bytes, burst_complete: bool = False) -> bytes:
    seq, session, req_op, offset = head
    body = HEADER.pack((seq + 1) & 0xFFFF, session, opcode, len(data), req_op,
                       int(burst_complete), offset) + data
    return body + bytes(PAYLOAD_LEN - len(body))


def _ack(head, data: bytes = b"", burst_complete: bool = False) -> bytes:
    return _reply(head, OP_ACK, data, burst_complete)


def _nak(head, error: int) -> bytes:
    return _reply(head, OP_NAK, bytes([error]))


def on_file_transfer_protocol(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    """FILE_TRANSFER_PROTOCOL request -> the replies, to the sender."""
    if msg.target_system not in (0, ep.cfg.sysid):
        return []
    if msg.target_component not in (0, ep.cfg.compid):
        return []
    replies = ep.ftp.handle(ep, bytes(msg.payload))
    ep.counters["ftp_requests"] += 1
    return [(link, mav.MAVLink_file_transfer_protocol_message(
        0, msg.get_srcSystem(), msg.get_srcComponent(), list(r))) for r in replies]

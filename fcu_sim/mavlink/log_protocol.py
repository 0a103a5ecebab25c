"""The MAVLink log protocol (LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA / LOG_DATA /
LOG_REQUEST_END / LOG_ERASE) serving the ULog files of :mod:`fcu_sim.ulog_recorder`, as
PX4 v1.14's ``mavlink_log_handler.cpp`` does:

* LOG_REQUEST_LIST scans the log directory (ids 0..n-1, oldest first) and answers one
  LOG_ENTRY per id in [start, end] (clamped to the last log), with ``num_logs``,
  ``last_log_num``, the size and ``time_utc`` = the file's modification time. With no logs,
  one LOG_ENTRY with every field 0.
* LOG_REQUEST_DATA (after a list, else ignored; an id not in the list ignored, no reply)
  streams LOG_DATA of 90 bytes from ``ofs`` for ``count`` bytes or to the end of the file
  as listed; a request at or past the end, or for 0 bytes, gets one LOG_DATA with count 0.
  A new request replaces the one being streamed.
* LOG_REQUEST_END stops and forgets the list; LOG_ERASE deletes every log.

LOG_DATA are sent from :meth:`LogServer.tick`, at most ``CHUNKS_PER_TICK`` per I/O tick
(PX4 sends as much as the link's buffer takes), so a download does not flood the UDP socket.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from fcu_sim.ulog_recorder import LogFile, erase_logs, list_logs

if TYPE_CHECKING:
    from fcu_sim.mavlink.endpoint import Endpoint, Out

CHUNK = 90  # LOG_DATA.data
CHUNKS_PER_TICK = 32  # 8,000 LOG_DATA/s at the 250 Hz I/O tick: ~720 kB/s


@dataclass
class _Transfer:
    link: str
    log_id: int
    ofs: int
    remaining: int
    empty_reply: bool  # nothing to send: one LOG_DATA with count 0


class LogServer:
    """The log handler's state: the list a client asked for, and the transfer under way.
    ``log_dir`` None: no onboard log (every list is empty)."""

    def __init__(self, log_dir: Path | None):
        self.log_dir = log_dir
        self.listing: list[LogFile] | None = None
        self.transfer: _Transfer | None = None

    def _scan(self) -> list[LogFile]:
        return list_logs(self.log_dir) if self.log_dir is not None else []

    def on_list(self, ep: Endpoint, msg, link: str) -> Out:
        self.listing = self._scan()
        self.transfer = None
        n = len(self.listing)
        if n == 0:
            return [(link, mav.MAVLink_log_entry_message(0, 0, 0, 0, 0))]
        first, last = min(msg.start, n - 1), min(msg.end, n - 1)
        return [(link, mav.MAVLink_log_entry_message(i, n, last, self.listing[i].time_utc,
                                                     self.listing[i].size))
                for i in range(first, last + 1)]

    def on_data(self, ep: Endpoint, msg, link: str) -> Out:
        if self.listing is None:
            ep.counters["log_data_unlisted"] += 1
            return []
        if msg.id >= len(self.listing):
            ep.counters["log_data_bad_id"] += 1
            return []
        size = self.listing[msg.id].size
        remaining = min(max(size - msg.ofs, 0), msg.count)
        self.transfer = _Transfer(link, msg.id, msg.ofs, remaining, remaining == 0)
        ep.counters["log_data_requests"] += 1
        return []

    def on_end(self, ep: Endpoint) -> Out:
        self.listing = self.transfer = None
        return []

    def on_erase(self, ep: Endpoint) -> Out:
        self.listing = self.transfer = None
        if self.log_dir is not None:
            n = erase_logs(self.log_dir)
            ep.events.append(f"LOG_ERASE: {n} logs deleted")
        return []

    def tick(self, ep: Endpoint) -> Out:
        """The next LOG_DATA of the transfer under way."""
        tr = self.transfer
        if tr is None:
            return []
        if tr.empty_reply:
            self.transfer = None
            return [(tr.link, mav.MAVLink_log_data_message(tr.log_id, tr.ofs, 0, [0] * CHUNK))]
        try:
            with open(self.listing[tr.log_id].path, "rb") as f:
                f.seek(tr.ofs)
                raw = f.read(min(tr.remaining, CHUNK * CHUNKS_PER_TICK))
        except OSError:
            raw = b""  # erased meanwhile: end with an empty chunk
        out: Out = []
        for k in range(0, len(raw), CHUNK):
            part = raw[k:k + CHUNK]
            out.append((tr.link, mav.MAVLink_log_data_message(
                tr.log_id, tr.ofs + k, len(part), list(part.ljust(CHUNK, b"\0")))))
        tr.ofs += len(raw)
        tr.remaining -= len(raw)
        if not raw:
            out.append((tr.link, mav.MAVLink_log_data_message(tr.log_id, tr.ofs, 0,
                                                              [0] * CHUNK)))
        if tr.remaining <= 0 or not raw:
            self.transfer = None
        ep.counters["log_data_sent"] += len(out)
        return out


def on_log_request_list(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    if not ep.for_us(msg):
        return []
    # the onboard log as of now: a disarm handled earlier in this tick closes its file
    # before the scan (else a client listing right after the disarm's ACK got the size
    # of a file still being written), and a file being written is listed as flushed
    ep.sync_log(t, wall)
    return ep.logs.on_list(ep, msg, link)


def on_log_request_data(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    return ep.logs.on_data(ep, msg, link) if ep.for_us(msg) else []


def on_log_request_end(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    return ep.logs.on_end(ep) if ep.for_us(msg) else []


def on_log_erase(ep: Endpoint, msg, link: str, t: float, wall: float) -> Out:
    return ep.logs.on_erase(ep) if ep.for_us(msg) else []


HANDLERS = {
    "LOG_REQUEST_LIST": on_log_request_list,
    "LOG_REQUEST_DATA": on_log_request_data,
    "LOG_REQUEST_END": on_log_request_end,
    "LOG_ERASE": on_log_erase,
}

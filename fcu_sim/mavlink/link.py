"""A MAVLink UDP link (the shell): a bound socket, a default destination, framing,
optional signing, counters.

As PX4 SITL (``docs/fcu_sim.md``): the link binds its own port and sends to a fixed
destination until the first valid packet arrives, then to that sender's address. After
that only a HEARTBEAT (a client announcing itself) from another address moves the link,
so that a stray or hostile sender of other messages cannot divert the telemetry.
Nothing here raises on bad input: every frame is split (:mod:`.frames`), checked for its
signature if the link requires signing (:mod:`.signing`) and decoded by pymavlink inside a
``try``; the outcome is counted.
"""

from __future__ import annotations

import errno
import socket
import time
from collections import Counter

from pymavlink.dialects.v20 import common as mav

from fcu_sim.mavlink.frames import header_ids, split_frames
from fcu_sim.mavlink.signing import SignatureChecker, timestamp_from_unix

MAX_DATAGRAMS_PER_POLL = 2000  # flood guard: the rest waits in the socket buffer


class LinkError(OSError):
    """A link that cannot be opened (port busy, bad address)."""


class UdpLink:
    def __init__(self, name: str, kind: str, bind: tuple[str, int], remote: tuple[str, int],
                 sysid: int, compid: int = 1, signing_key: bytes | None = None,
                 link_id: int = 0):
        self.name = name
        self.kind = kind
        self.bind_addr = bind
        self.remote = remote
        self.counters: Counter[str] = Counter()
        self.mav = mav.MAVLink(None, sysid, compid)
        self.mav.robust_parsing = True
        self.checker = SignatureChecker(signing_key) if signing_key else None
        if signing_key:
            self.mav.signing.secret_key = signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = timestamp_from_unix(time.time())
        self._decoder = mav.MAVLink(None, 0, 0)  # no key: signatures are checked above
        self._decoder.robust_parsing = True
        self.sock: socket.socket | None = None
        self.peer: tuple[str, int] | None = None

    def open(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(self.bind_addr)
        except OSError as exc:
            sock.close()
            host, port = self.bind_addr
            if exc.errno == errno.EADDRINUSE:
                raise LinkError(exc.errno, f"{self.name} link: UDP port {port} on {host} is "
                                "busy (another fcu-sim with this --instance?); choose another "
                                "--instance or port") from exc
            raise LinkError(exc.errno, f"{self.name} link: cannot bind UDP {host}:{port}: "
                            f"{exc.strerror}") from exc
        sock.setblocking(False)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock = sock

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    # ---- receive ------------------------------------------------------------------------
    def poll(self) -> list:
        """Every decodable, acceptable message waiting on the socket."""
        out = []
        if self.sock is None:
            return out
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ECONNREFUSED from an earlier send: harmless on UDP
                self.counters["socket_errors"] += 1
                continue
            self.counters["datagrams"] += 1
            msgs = self.decode(data)
            if msgs and self.peer != addr and (
                    self.peer is None or any(m.get_type() == "HEARTBEAT" for m in msgs)):
                self.peer = addr
                self.counters["peer_changes"] += 1
            out.extend(msgs)
        return out

    def decode(self, data: bytes) -> list:
        frames, skipped = split_frames(data)
        if skipped:
            self.counters["bytes_skipped"] += skipped
        out = []
        now = timestamp_from_unix(time.time()) if self.checker else 0
        for frame in frames:
            self.counters["frames"] += 1
            if self.checker is not None:
                verdict = self.checker.check(frame, now)
                if verdict != "ok":
                    self.counters[f"rejected_{verdict}"] += 1
                    continue
            sysid, _, _ = header_ids(frame)
            if sysid == 0:
                self.counters["bad_sysid"] += 1
                continue
            try:
                msg = self._decoder.decode(bytearray(frame))
            except Exception:  # noqa: BLE001 -- pymavlink raises many kinds on bad bytes
                self.counters["bad_frames"] += 1
                continue
            if msg is None or msg.get_type() in ("BAD_DATA", "UNKNOWN") or \
                    msg.get_type().startswith("UNKNOWN"):
                self.counters["unknown_frames"] += 1
                continue
            out.append(msg)
        return out

    # ---- send ---------------------------------------------------------------------------
    def send(self, msg) -> bool:
        if self.sock is None:
            return False
        try:
            buf = msg.pack(self.mav)
        except Exception:  # noqa: BLE001 -- a field out of its wire range: count, never crash
            self.counters["pack_errors"] += 1
            return False
        try:
            self.sock.sendto(buf, self.peer or self.remote)
        except OSError:
            self.counters["send_errors"] += 1
            return False
        self.counters["sent"] += 1
        return True

    @property
    def signing_counters(self):
        return None if self.checker is None else self.checker.counters

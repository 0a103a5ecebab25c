"""The FCC in lockstep with the arena (``fcc --lockstep``, :mod:`learnfly.lockstep`).

Instead of MAVSDK on wall time, the FCC speaks plain MAVLink on the API link through
:class:`fcc.mavlink_fcu.MavlinkFcu` (the messages MAVSDK would send) and steps its core
once per fcu-sim tick marker, in the order the in-process arena uses
(:mod:`gcs.inprocess`): the FCU's messages of the tick, the GCS's commands, the mocap
frames of the tick (complete once the cameras' done mark for it has come), the step, its
MAVLink messages and the done marker. A GCS whose grants stop, or cameras that stop, for
:data:`learnfly.lockstep.SILENT_WALL` s of wall time are named in one line and no longer
waited for: the GCS-lost hold and landing, or the FCU's vision failsafe, then act.
"""

from __future__ import annotations

import logging
import math
import queue
import socket
import threading
import time
from collections import deque
from urllib.parse import urlparse

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcc.core import FccCore
from fcc.mavlink_fcu import MavlinkFcu
from learnfly import commands as cmds
from learnfly import keys
from learnfly import lockstep as ls
from learnfly import messages as msg
from learnfly.arena_secret import resolve
from learnfly.clock import SimClock
from learnfly.command_auth import CommandVerifier
from learnfly.commands import CommandError
from learnfly.supervision import OrphanExit, ParentWatch
from learnfly.transport import open_session

log = logging.getLogger("fcc")
FCC_SYSID, FCC_COMPID = 1, 191  # MAVSDK as a companion computer


def udp_address(url: str) -> tuple[str, int]:
    """``udpin://127.0.0.1:14540`` -> ("127.0.0.1", 14540)."""
    u = urlparse(url)
    if u.scheme not in ("udpin", "udp") or u.port is None:
        raise ValueError(f"--fcu {url!r}: lockstep needs udpin://HOST:PORT")
    return (u.hostname or "127.0.0.1"), u.port


class LockstepFcc:
    """One FCC core on the arena's lockstep clock; :meth:`run` until stopped."""

    def __init__(self, core: FccCore, args, stop: threading.Event):
        self.core, self.a, self.stop = core, args, stop
        self.secret = resolve(args.secret)
        self.auth = CommandVerifier(self.secret) if self.secret is not None else None
        self.clock = SimClock(1.0)
        self.commands: queue.Queue = queue.Queue()
        self.frames: queue.Queue = queue.Queue()
        self._cond = threading.Condition()
        self.grant: ls.Grant | None = None
        self.grant_wall = time.monotonic()
        self.mocap_t = -math.inf
        # (t, poses published up to then) of the cameras' marks: they may be a tick ahead,
        # so a tick takes exactly the poses of its own mark
        self.mocap_marks: deque[tuple[float, int]] = deque(maxlen=64)
        self.poses_taken = 0
        self.mocap_wall = time.monotonic()
        self.poses_in = self.commands_in = 0  # samples received (decoded or dropped)
        self.n_status = self.n_setpoints = 0  # messages published
        self.gcs_released = self.mocap_released = False
        self.fcu: MavlinkFcu | None = None
        self.heard_wall = time.monotonic()  # wall time of fcu-sim's newest datagram
        self._events_logged = 0

    # ---- Zenoh callbacks (other threads) ------------------------------------------------
    def _on_mocap(self, sample) -> None:
        m = msg.receive(sample, msg.decode_mocap, "mocap", log, now=self.clock.window_refs)
        self.frames.put(m)  # None for a dropped one: the queue stays in step with the count
        with self._cond:
            self.poses_in += 1
            self._cond.notify_all()

    def _on_mark(self, sample) -> None:
        m = msg.receive(sample, ls.decode_mark,
                        "mocap mark", log)
        if m is not None:
            with self._cond:
                if m["t"] > self.mocap_t:
                    self.mocap_t = m["t"]
                    self.mocap_marks.append((m["t"], m["n"].get("poses", 0)))
                self.mocap_wall = time.monotonic()
                self._cond.notify_all()

    def _on_command(self, sample) -> None:
        if self.auth is not None and not self.auth.accepts(sample, log):
            return  # a foreign sender: dropped, counted (reason "sender"), and not one of
            # the GCS's commands that the grant counts
        got = cmds.receive(sample, log, now=self.clock.window_refs)
        if got is not None:
            self.commands.put(got)
        with self._cond:
            self.commands_in += 1
            self._cond.notify_all()

    def _on_grant(self, sample) -> None:
        m = msg.receive(sample, lambda raw: {"g": ls.Grant.decode(raw)}, "lockstep grant", log)
        if m is not None:
            with self._cond:
                self.grant_wall = time.monotonic()
                if self.grant is None or m["g"].seq >= self.grant.seq:
                    self.grant = m["g"]
                self._cond.notify_all()

    # ---- the loop -----------------------------------------------------------------------
    def run(self) -> int:
        a = self.a
        veh, body = a.vehicle, a.body or a.vehicle
        session = open_session(connect=a.zenoh_connect, secret=self.secret, role="fcc",
                               allow_remote=a.allow_remote)
        subs = [session.declare_subscriber(keys.mocap_key(body), self._on_mocap),
                session.declare_subscriber(ls.mocap_key(body), self._on_mark),
                session.declare_subscriber(keys.command_key(veh), self._on_command),
                session.declare_subscriber(ls.GRANT_KEY, self._on_grant)]
        self.pub_status = session.declare_publisher(keys.status_key(veh))
        self.pub_sp = session.declare_publisher(keys.setpoint_key(veh))
        self.pub_mark = session.declare_publisher(ls.fcc_key(veh))
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.bind(udp_address(a.fcu))
        sock.settimeout(0.25)
        self.sock, self.peer = sock, None
        self.packer = mav.MAVLink(None, FCC_SYSID, FCC_COMPID)
        self.decoder = mav.MAVLink(None, 0, 0)
        self.decoder.robust_parsing = True
        log.info("lockstep: API link on udp %s:%d, waiting for fcu-sim's ticks",
                 *sock.getsockname())
        parent = ParentWatch(a.parent_pid) if a.parent_pid is not None else None
        orphan = OrphanExit()
        try:
            while not self.stop.is_set():
                got = self._until_marker()
                if got is None:
                    if self.peer is None:
                        self.pub_mark.put(ls.encode_mark(-1.0, status=0, setpoints=0))
                    if parent is not None and parent.gone() and self._orphan(orphan, parent):
                        break
                    continue
                k, fcu_msgs = got
                self._tick(k, fcu_msgs)
                if parent is not None and self.gcs_released and parent.gone() and \
                        self._orphan(orphan, parent):
                    break
        finally:
            for s in subs:
                s.undeclare()
            session.close()
            sock.close()
        return 0

    def _orphan(self, orphan: OrphanExit, parent: ParentWatch) -> bool:
        """The spawning gcs is gone: fcu-sim runs free after ``SILENT_WALL`` and the GCS-lost
        hold and landing follow; exit once the FCU reports the vehicle disarmed on the
        ground, or fcu-sim has been silent for twice as long (it is gone too)."""
        if math.isnan(orphan.since):
            log.warning("the gcs that started this fcc (pid %d) is gone: holding and landing "
                        "as for a lost GCS link, then exiting", parent.pid)
        fcu = self.core.fcu
        silent = time.monotonic() - self.heard_wall > 2 * ls.SILENT_WALL
        return orphan.update(time.monotonic(), (not fcu.armed and not fcu.in_air) or silent)

    def _until_marker(self) -> tuple[int, list] | None:
        """The FCU's messages up to its next tick marker (None: nothing for 0.25 s)."""
        out = []
        while not self.stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except TimeoutError:
                if not out:
                    return None
                continue
            if self.peer is not None and addr != self.peer:
                continue  # only fcu-sim's API link speaks here (a stray sender is ignored)
            self.heard_wall = time.monotonic()
            try:
                decoded = self.decoder.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - pymavlink raises many kinds on bad bytes
                continue
            for m in decoded:
                k = ls.marker(m, ls.TICK_NAME)
                if k is None:
                    out.append(m)
                    continue
                self.peer = addr
                if self.fcu is None:
                    self.fcu = MavlinkFcu(m.get_srcSystem(), m.get_srcComponent())
                return k, out
        return None

    def _wait_inputs(self, t: float) -> None:
        """Until the cameras' mark for ``t`` and a grant beyond ``t`` (or their release).
        The cameras count as silent only while this tick waits for them: after a stall of
        the whole arena (no grant, so no truth, so no marks) their last mark is old, yet
        they answer the first tick after it."""
        wait_start = time.monotonic()
        with self._cond:
            while not self.stop.is_set():
                mocap_ok = self.mocap_released or (self.mocap_t >= t - 1e-9
                                                    and self.poses_in >= self._poses_at(t))
                g = self.grant
                if g is not None and g.release and not self.gcs_released:
                    self.gcs_released = True
                    log.warning("lockstep: the GCS released the arena: running free")
                grant_ok = self.gcs_released or (
                    g is not None and g.covers(t)
                    and self.commands_in >= g.n.get(self.a.vehicle, 0))
                if mocap_ok and grant_ok:
                    return
                now = time.monotonic()
                if not mocap_ok and now - max(self.mocap_wall, wait_start) > ls.SILENT_WALL:
                    self.mocap_released = True
                    log.warning("lockstep: no mocap mark for %g s of wall time (gcs mocap "
                                "gone?): going on without the cameras", ls.SILENT_WALL)
                if not grant_ok and now - self.grant_wall > ls.SILENT_WALL:
                    self.gcs_released = True
                    log.warning("lockstep: no grant from the GCS for %g s of wall time: "
                                "running free (GCS-lost hold and landing)", ls.SILENT_WALL)
                self._cond.wait(0.25)

    def _poses_at(self, t: float) -> int:
        """Poses the cameras had published with their mark of tick ``t`` (lock held)."""
        n = self.poses_taken
        for tm, count in self.mocap_marks:
            if tm <= t + 1e-9:
                n = count
        return n

    def _tick(self, k: int, fcu_msgs: list) -> None:
        core, fcu, t = self.core, self.fcu, ls.io_time(k)
        self.clock.observe(t)
        for m in fcu_msgs:
            fcu.on_message(m, t)
        self._wait_inputs(t)
        while not self.commands.empty():
            t_sent, cmd = self.commands.get_nowait()
            try:
                core.on_command(t, cmd)
            except CommandError as exc:
                log.warning("%s", exc)
        with self._cond:
            due = self.poses_in if self.mocap_released else self._poses_at(t)
        while self.poses_taken < due:
            f = self.frames.get()
            self.poses_taken += 1
            if f is None:
                continue
            core.on_mocap(t, f["capture_time"], np.array(f["position"]),
                          np.array(f["quaternion"]), bool(f["valid"]))
        seen = fcu.digest()
        if seen is not None:
            core.on_fcu(t, seen)
        last = core.sent[-1] if core.sent else None
        for action in core.step(t):
            fcu.execute(action, t)
        fcu.tick(t)
        for m in fcu.take():
            self._send(m)
        self._send(mav.MAVLink_named_value_int_message(round(t * 1e3), ls.DONE_NAME.encode(), k))
        new = []
        for rec in reversed(core.sent):
            if rec is last:
                break
            new.append(rec)
        for rec in reversed(new):
            self.pub_sp.put(msg.encode_json(rec.t, rec.to_dict()))
            self.n_setpoints += 1
        if k % ls.STATUS_TICKS == 0:
            self.pub_status.put(msg.encode_json(t, core.status()))
            self.n_status += 1
        if k % ls.HEARTBEAT_TICKS == 0 and not self.gcs_released:
            core.on_command(t, cmds.Heartbeat())  # the grants are the GCS's heartbeat
        while len(core.events) > self._events_logged:
            log.info("event: %s", core.events[self._events_logged])
            self._events_logged += 1
        g = self.grant
        if not self.gcs_released and g is not None and not g.covers(ls.io_time(k + 1)):
            # the last tick before the horizon, with what the GCS must have received
            self.pub_mark.put(ls.encode_mark(t, status=self.n_status,
                                             setpoints=self.n_setpoints))

    def _send(self, m) -> None:
        try:
            self.sock.sendto(m.pack(self.packer), self.peer)
        except Exception as exc:  # noqa: BLE001 - unpackable field or socket error: count
            log.warning("MAVLink %s not sent: %s", m.get_type(), exc)


__all__ = ["LockstepFcc", "udp_address"]

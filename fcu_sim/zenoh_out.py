"""What ``fcu-sim`` publishes on Zenoh, from one session: the world truth
(``learnfly/world/<name>/truth``, binary ``world.truth``) and the FCU telemetry
(``learnfly/fcu/<name>/telemetry``, JSON, :mod:`fcu_sim.telemetry_digest`).

The session is opened in the background: the autopilot flies at once, a hub that is not
there yet is a warning, and both streams are published from the moment the session opens.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from learnfly import keys

log = logging.getLogger("fcu-sim")
RETRY_S = 0.5  # wall s between two attempts to open the session


class ZenohOut:
    """The Zenoh publishers of one vehicle.

    Parameters
    ----------
    name : str
        The vehicle's name in the keys.
    listen, connect : list of str
        Zenoh endpoints (checked by :func:`learnfly.transport.session_config`).
    telemetry : bool
        Declare the telemetry publisher too.
    secret : str or None
        The arena secret file (else ``$LEARNFLY_ARENA_SECRET``, else an open arena).
    allow_remote : bool
        Accept endpoints off loopback (``--allow-remote``; needs the secret).
    """

    def __init__(self, name: str, listen: list[str], connect: list[str], telemetry: bool,
                 secret: str | None = None, allow_remote: bool = False):
        from learnfly.arena_secret import resolve
        from learnfly.transport import check_endpoint, check_remote

        self.secret = resolve(secret)  # a bad file: ArenaSecretError (a ValueError), exit 1
        self.allow_remote = allow_remote
        for endpoint in (*listen, *connect):  # bad endpoints: ValueError, exit 1
            check_endpoint(endpoint, allow_remote)
        check_remote(allow_remote, self.secret)
        self.truth_key = keys.truth_key(name)
        self.telemetry_key = keys.telemetry_key(name) if telemetry else None
        self.listen, self.connect = listen, connect
        self.session = None
        self._truth = None
        self._telemetry = None
        self.counts = {"truth": 0, "telemetry": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._open, daemon=True)

    def start(self) -> None:
        """Start opening the session in the background."""
        self._thread.start()

    def _open(self) -> None:
        from learnfly.transport import TransportError, open_session

        warned = False
        while not self._stop.is_set():
            try:
                session = open_session(listen=self.listen, connect=self.connect, wait=2.0,
                                       secret=self.secret, role="fcu",
                                       allow_remote=self.allow_remote)
            except TransportError as exc:
                if not warned:
                    log.warning("zenoh: %s; retrying, the truth is published once it opens",
                                exc)
                    warned = True
                self._stop.wait(RETRY_S)
                continue
            if self._stop.is_set():
                session.close()
                return
            self.session = session
            if self.telemetry_key is not None:
                self._telemetry = session.declare_publisher(self.telemetry_key)
            self._truth = session.declare_publisher(self.truth_key)
            log.info("zenoh: publishing %s%s (listen %s, connect %s)", self.truth_key,
                     f" and {self.telemetry_key}" if self.telemetry_key else "", self.listen,
                     self.connect)
            return

    def publish_truth(self, t: float, sim) -> None:
        """The true rigid-body state of ``sim`` at sim time ``t`` (once the session is up)."""
        if self._truth is None:
            return
        from learnfly.payloads import encode_truth

        b = sim.body
        self._truth.put(encode_truth(t, b.position, b.quaternion, b.velocity, b.rates,
                                     bool(b.on_ground), sim.commander.armed))
        self.counts["truth"] += 1

    def publish_telemetry(self, t: float, body: dict[str, Any]) -> None:
        """One telemetry message (``body`` of :func:`fcu_sim.telemetry_digest.digest`)."""
        if self._telemetry is None:
            return
        from learnfly.messages import encode_json

        self._telemetry.put(encode_json(t, body))
        self.counts["telemetry"] += 1

    @property
    def telemetry_ready(self) -> bool:
        """Whether a telemetry message would be published now."""
        return self._telemetry is not None

    def close(self, timeout: float = 5.0) -> None:
        """Stop opening, close the session (nothing to do after that on shutdown)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        if self.session is not None:
            try:
                self.session.close()
            except Exception:  # noqa: BLE001 -- closing on shutdown: nothing left to do
                pass


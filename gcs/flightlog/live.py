"""The live view: a Foxglove WebSocket server on the run log's foxglove-sdk context.

:class:`LiveView` starts ``foxglove.start_server`` with the :class:`~gcs.flightlog.FlightLog`'s
context, so every channel of the MCAP (same topics, same schemas: the Foxglove protobuf
ones and the JSON ones of :mod:`gcs.flightlog.schemas`) is also served live; a client gets
the messages of the channels it subscribes to as they are logged. Two capabilities:

* **Time**: the server broadcasts the newest logged **sim time** (ns, the MCAP's
  ``log_time``) at most every ``time_period`` of sim time (default 10 ms), so Foxglove's
  clock is the arena's, as in the file.
* **Parameters**: the PX4 parameter snapshot of every vehicle (the one written to
  ``/provenance``), named ``<vehicle>/<PARAM>``; read-only (a set request is answered
  with the unchanged values and a warning status).

With ``pace`` (the in-process arena, which otherwise runs as fast as the CPU allows), the
log's thread is held back so that sim time runs at most ``pace`` times wall time: a viewer
sees the flight as it happens. When the view stops, a subscribed client gets ``linger``
wall seconds to drain the server's queue.

Bound to 127.0.0.1 unless told otherwise (docs/flightlog.md, "Live view"). Open
``layouts/learnfly.json`` in Foxglove for a ready layout.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from typing import Any

import foxglove
from foxglove.websocket import (
                                Capability,
                                ChannelView,
                                Client,
                                Parameter,
                                ServerListener,
                                StatusLevel,
                                WebSocketServer,
)

from gcs.flightlog.writer import FlightLog

DEFAULT_PORT = 8765  # Foxglove's default WebSocket port
TIME_PERIOD = 0.01  # s of sim time between Time broadcasts
BACKLOG = 16384  # messages queued per client before the server drops the oldest


class _Listener(ServerListener):
    """Answers the Parameters requests from the snapshot."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.view.subscriptions += 1

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self.view.parameters(param_names)

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        srv = self.view.server
        if srv is not None:
            srv.publish_status("learnfly: PX4 parameters are read-only in the live view "
                               "(set them in the vehicle file or with fcu-sim --param)",
                               StatusLevel.Warning)
        return self.view.parameters([p.name for p in parameters])


class LiveView:
    """A Foxglove WebSocket server serving a :class:`FlightLog`'s channels live.

    Parameters
    ----------
    flog : an open FlightLog
    port : TCP port (0: any free port; see :attr:`port`), default 8765
    host : bind address, default 127.0.0.1
    time_period : sim seconds between Time broadcasts
    pace : hold sim time to at most ``pace`` x wall time (None: do not hold)
    linger : wall seconds a subscribed client gets to drain the queue at :meth:`stop`
    """

    def __init__(self, flog: FlightLog, port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                 time_period: float = TIME_PERIOD, pace: float | None = None,
                 linger: float = 1.0):
        if flog.context is None:
            raise ValueError("LiveView: the flight log is not open")
        if not 0 <= int(port) <= 65535:
            raise ValueError(f"LiveView: port = {port}, must be in [0, 65535]")
        if pace is not None and not pace > 0:
            raise ValueError(f"LiveView: pace = {pace}, must be > 0 (sim s per wall s)")
        self.flog, self.host, self.requested_port = flog, host, int(port)
        self.pace, self.linger = pace, float(linger)
        self.subscriptions = 0  # channel subscriptions by clients so far
        self._origin: tuple[int, float] | None = None  # (sim ns, wall s) of pacing start
        self.server: WebSocketServer | None = None
        self.time_broadcasts = 0
        self._period_ns = round(time_period * 1e9)
        self._last_ns: int | None = None
        self._params: dict[str, float] = {}
        self._lock = threading.Lock()

    def start(self) -> LiveView:
        """Start the server (``RuntimeError`` with the reason if the port is taken)."""
        self.server = foxglove.start_server(
            name="learnfly", host=self.host, port=self.requested_port,
            capabilities=[Capability.Time, Capability.Parameters],
            server_listener=_Listener(self), context=self.flog.context,
            message_backlog_size=BACKLOG)
        self.flog.add_time_listener(self._on_time)
        return self

    @property
    def port(self) -> int:
        return self.server.port if self.server is not None else self.requested_port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        """Stop the server (idempotent)."""
        srv, self.server = self.server, None
        if srv is not None:
            if self.subscriptions:
                time.sleep(self.linger)  # the client's queue drains meanwhile
            srv.stop()

    def _on_time(self, t_ns: int) -> None:
        if self.pace is not None:
            now = time.monotonic()
            if self._origin is None:
                self._origin = (t_ns, now)
            ahead = (t_ns - self._origin[0]) / 1e9 / self.pace - (now - self._origin[1])
            if ahead > 0.001:
                time.sleep(ahead)
        srv = self.server
        if srv is None or (self._last_ns is not None and t_ns - self._last_ns < self._period_ns):
            return
        self._last_ns = t_ns
        srv.broadcast_time(t_ns)
        self.time_broadcasts += 1

    # ---- parameters -----------------------------------------------------------------
    def set_vehicle_parameters(self, vehicles: Mapping[str, Any]) -> None:
        """Serve the PX4 snapshots of a ``/provenance`` ``vehicles`` mapping
        (``{name: {"px4_params": {PARAM: value}}}``); subscribed clients get them at once."""
        params = {f"{veh}/{k}": float(v) for veh, rec in vehicles.items()
                  for k, v in (rec.get("px4_params") or {}).items()}
        with self._lock:
            self._params.update(params)
        srv = self.server
        if srv is not None and params:
            srv.publish_parameter_values([Parameter(k, value=v) for k, v in params.items()])

    def parameters(self, names: list[str] | None = None) -> list[Parameter]:
        """The named parameters that exist (all of them for an empty list)."""
        with self._lock:
            keys = sorted(self._params) if not names else [n for n in names
                                                            if n in self._params]
            return [Parameter(k, value=self._params[k]) for k in keys]


__all__ = ["DEFAULT_PORT", "LiveView"]

"""Zenoh sessions of learnfly: loopback-only peer configs, never Zenoh's defaults.

Zenoh's default config listens on every interface and joins multicast scouting; here a
session is always a peer with explicit endpoints and multicast and gossip scouting off
(docs/architecture.md, "Zenoh"). One side listens (``tcp/127.0.0.1:7447`` by default, the GCS), the
others connect; several hosts need a ``zenohd`` router and ``connect`` endpoints only.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
_ENDPOINT = re.compile(r"^(tcp|udp|quic|tls)/(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")


class TransportError(ValueError):
    """A Zenoh endpoint or configuration that learnfly does not allow."""


def check_endpoint(endpoint: str, allow_remote: bool = False) -> str:
    """Validate ``proto/host:port``; refuse wildcard hosts, and non-loopback hosts unless
    ``allow_remote``."""
    m = _ENDPOINT.match(endpoint)
    if not m:
        raise TransportError(f"Zenoh endpoint {endpoint!r}: expected proto/host:port, "
                             f"e.g. {DEFAULT_ENDPOINT}")
    host, port = m.group(2), int(m.group(3))
    if not 0 < port < 65536:
        raise TransportError(f"Zenoh endpoint {endpoint!r}: port {port} out of range")
    if host in ("0.0.0.0", "[::]", "::"):
        raise TransportError(f"Zenoh endpoint {endpoint!r}: wildcard addresses are not "
                             "allowed; name the interface (127.0.0.1 on one machine)")
    loopback = host in ("127.0.0.1", "localhost", "[::1]") or host.startswith("127.")
    if not loopback and not allow_remote:
        raise TransportError(f"Zenoh endpoint {endpoint!r} is not on loopback; pass "
                             "allow_remote (a router set-up) to use it")
    return endpoint


def session_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                   allow_remote: bool = False, connect_timeout_ms: int | None = None,
                   mode: str | None = None) -> dict:
    """The JSON config of a learnfly Zenoh session (a plain dict, for logs and tests).

    ``mode`` defaults to ``"peer"`` for a session that listens and ``"client"`` for one that
    only connects: with scouting off, peers that connect to the same listener never find
    each other (measured: nothing passes from one to the other), while clients are routed
    by the session they connect to. So the arena is a star: the hub (``gcs mocap``)
    listens, every other process connects as a client, and messages between any two go
    through the hub. ``"router"`` is accepted too.
    """
    if mode is None:
        mode = "peer" if listen else "client"
    if not listen and not connect:
        raise TransportError("a Zenoh session needs at least one listen or connect endpoint")
    if mode not in ("peer", "router", "client"):
        raise TransportError(f"Zenoh mode {mode!r}: learnfly uses 'peer', 'client' or 'router'")
    cfg: dict = {
        "mode": mode,
        "listen": {"endpoints": [check_endpoint(e, allow_remote) for e in listen]},
        "connect": {"endpoints": [check_endpoint(e, allow_remote) for e in connect]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if connect_timeout_ms is not None:
        cfg["connect"]["timeout_ms"] = connect_timeout_ms
    return cfg


def open_session(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 allow_remote: bool = False, mode: str | None = None, wait: float = 15.0):
    """Open a Zenoh session with :func:`session_config` (imports zenoh lazily).

    A client waits up to ``wait`` wall seconds for the session it connects to (processes
    started together come up in any order), then fails with a message naming it.
    """
    import zenoh

    cfg = session_config(listen, connect, allow_remote, mode=mode)
    deadline = time.monotonic() + (wait if cfg["mode"] == "client" else 0.0)
    while True:
        try:
            return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))
        except Exception as exc:  # zenoh raises its own ZError
            if time.monotonic() >= deadline:
                raise TransportError(f"cannot open the Zenoh session {json.dumps(cfg)}: {exc}"
                                     f" (is the arena hub, gcs mocap, listening there?)"
                                     ) from exc
            time.sleep(0.2)

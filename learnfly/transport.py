"""Zenoh sessions of learnfly: explicit endpoints, loopback unless asked, never Zenoh's
defaults.

Zenoh's default config listens on every interface and joins multicast scouting; here a
session always has explicit endpoints and multicast and gossip scouting off
(docs/architecture.md, "Zenoh"). One side listens (``tcp/127.0.0.1:7447`` by default, the
hub ``gcs mocap``), the others connect. An endpoint off loopback is accepted only with
``allow_remote`` (the ``--allow-remote`` flag of every CLI) and only on an authenticated
arena: a remote link without the arena secret is refused (:func:`check_remote`; the arena on
several hosts: docs/multi-host.md).

Given the arena's secret (:mod:`learnfly.arena_secret`), the arena is authenticated (issue
15): the hub (the session that listens) accepts only clients that prove a role's password
(Zenoh's user/password authentication, ``transport.auth.usrpwd``: a challenge-response, the
password never crosses the link) and applies access control by user name
(``access_control``, default deny; :data:`PUBLISH` and :data:`SUBSCRIBE` say which role may
put and subscribe on which key). A session without the secret cannot open a link to the hub
at all, so it can neither publish nor subscribe.
"""

from __future__ import annotations

import ipaddress
import json
import os
import re
import sys
import tempfile
import time
from collections.abc import Sequence

from learnfly.arena_secret import ROLES, ArenaSecret
from learnfly.keys import ROOT

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
_ENDPOINT = re.compile(r"^(tcp|udp|quic|tls)/(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")

# which role may put (PUBLISH) and subscribe (SUBSCRIBE) on which key (learnfly.keys); the
# hub (gcs mocap) publishes the mocap poses from its own session, which ACL does not filter
_TRUTH, _MOCAP, _COMMAND = f"{ROOT}/world/*/truth", f"{ROOT}/mocap/*/pose", f"{ROOT}/fcc/*/command"
_STATUS, _SETPOINT, _TELEMETRY = (f"{ROOT}/fcc/*/status", f"{ROOT}/fcc/*/setpoint",
                                  f"{ROOT}/fcu/*/telemetry")
# lockstep (learnfly/lockstep.py): the GCS grants, fcu-sim and the FCC mark their own key;
# the marks carry only counts, so every role may read them
_GRANT, _LS = f"{ROOT}/lockstep/grant", f"{ROOT}/lockstep/**"
_LS_FCU, _LS_FCC = f"{ROOT}/lockstep/*/fcu", f"{ROOT}/lockstep/*/fcc"
PUBLISH = {"gcs": (_COMMAND, _GRANT), "fcc": (_STATUS, _SETPOINT, _LS_FCC),
           "fcu": (_TRUTH, _TELEMETRY, _LS_FCU)}
SUBSCRIBE = {"gcs": (_TRUTH, _MOCAP, _STATUS, _SETPOINT, _TELEMETRY, _LS),
             "fcc": (_MOCAP, _COMMAND, _LS), "fcu": (_LS,)}


class TransportError(ValueError):
    """A Zenoh endpoint or configuration that learnfly does not allow."""


def _is_loopback(host: str) -> bool:
    """Whether ``host`` (an endpoint's host part) is a loopback address: parsed, so that
    ``127.evil.example`` is not taken for one; ``localhost`` is the only name allowed."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


REMOTE_NEEDS_SECRET = ("remote links need the arena secret (--secret FILE or "
                       "$LEARNFLY_ARENA_SECRET): an open arena stays on loopback")


def is_loopback_endpoint(endpoint: str) -> bool:
    """Whether a (valid) endpoint's host is a loopback address."""
    m = _ENDPOINT.match(endpoint)
    return bool(m) and _is_loopback(m.group(2))


def check_remote(allow_remote: bool, secret: ArenaSecret | None) -> None:
    """``--allow-remote`` needs the arena secret: raise :class:`TransportError` otherwise."""
    if allow_remote and secret is None:
        raise TransportError(f"--allow-remote: {REMOTE_NEEDS_SECRET}")


def check_host(host: str, allow_remote: bool = False, what: str = "address") -> str:
    """Validate a MAVLink UDP host (an IPv4 address or ``localhost``): loopback, or any
    named interface with ``allow_remote``; never a wildcard (name the interface)."""
    if host == "localhost":
        return "127.0.0.1"
    try:
        ip = ipaddress.IPv4Address(host)
    except ValueError:
        raise TransportError(f"{what} {host!r}: expected an IPv4 address, e.g. 127.0.0.1"
                             ) from None
    if ip.is_unspecified:
        raise TransportError(f"{what} {host!r}: wildcard addresses are not allowed; name the "
                             "interface (127.0.0.1 on one machine)")
    if not ip.is_loopback and not allow_remote:
        raise TransportError(f"{what} {host!r} is not on loopback; pass --allow-remote (with "
                             "the arena secret) to use it")
    return host


def add_remote_option(parser) -> None:
    """The ``--allow-remote`` flag of every arena CLI."""
    parser.add_argument("--allow-remote", action="store_true",
                        help="accept Zenoh endpoints and MAVLink addresses off loopback (the "
                             "arena on several hosts, docs/multi-host.md); needs --secret")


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
    if not _is_loopback(host) and not allow_remote:
        raise TransportError(f"Zenoh endpoint {endpoint!r} is not on loopback; pass "
                             "--allow-remote (with the arena secret) to use it")
    return endpoint


def access_control() -> dict:
    """The hub's ``access_control`` config: default deny; per role, ingress puts on what it
    publishes and subscriptions to what it reads, egress puts of what it reads and the
    subscriber declarations its publishers match."""
    rules, policies = [], []
    for role in ROLES:
        pub, sub = PUBLISH[role], SUBSCRIBE[role]
        ids = []
        for name, messages, flow, keys in (("put-in", "put", "ingress", pub),
                                           ("sub-in", "declare_subscriber", "ingress", sub),
                                           ("put-out", "put", "egress", sub),
                                           ("sub-out", "declare_subscriber", "egress", pub)):
            if keys:
                ids.append(f"{role}-{name}")
                rules.append({"id": ids[-1], "permission": "allow", "messages": [messages],
                              "flows": [flow], "key_exprs": list(keys)})
        policies.append({"id": f"{role}-policy", "rules": ids, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": [{"id": r, "usernames": [r]} for r in ROLES], "policies": policies}


def session_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                   allow_remote: bool = False, connect_timeout_ms: int | None = None,
                   mode: str | None = None, secret: ArenaSecret | None = None,
                   role: str | None = None, dictionary_file: str | None = None) -> dict:
    """The JSON config of a learnfly Zenoh session (a plain dict, for logs and tests).

    ``mode`` defaults to ``"peer"`` for a session that listens and ``"client"`` for one that
    only connects: with scouting off, peers that connect to the same listener never find
    each other (measured: nothing passes from one to the other), while clients are routed
    by the session they connect to. So the arena is a star: the hub (``gcs mocap``)
    listens, every other process connects as a client, and messages between any two go
    through the hub. ``"router"`` is accepted too.

    With ``secret``: a session that connects authenticates as ``role`` (one of
    :data:`learnfly.arena_secret.ROLES`); one that listens checks its clients against
    ``dictionary_file`` (``user:password`` lines, written by :func:`open_session`) and
    applies :func:`access_control`.
    """
    if mode is None:
        mode = "peer" if listen else "client"
    if not listen and not connect:
        raise TransportError("a Zenoh session needs at least one listen or connect endpoint")
    if mode not in ("peer", "router", "client"):
        raise TransportError(f"Zenoh mode {mode!r}: learnfly uses 'peer', 'client' or 'router'")
    listen = [check_endpoint(e, allow_remote) for e in listen]
    connect = [check_endpoint(e, allow_remote) for e in connect]
    remote = [e for e in (*listen, *connect) if not is_loopback_endpoint(e)]
    if remote and secret is None:
        raise TransportError(f"Zenoh endpoint {remote[0]!r}: {REMOTE_NEEDS_SECRET}")
    cfg: dict = {
        "mode": mode,
        "listen": {"endpoints": listen},
        "connect": {"endpoints": connect},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if connect_timeout_ms is not None:
        cfg["connect"]["timeout_ms"] = connect_timeout_ms
    if secret is not None:
        usrpwd: dict = {}
        if connect:
            if role not in ROLES:
                raise TransportError(f"arena role {role!r}: a session that connects to an "
                                     f"authenticated hub is one of {', '.join(ROLES)}")
            usrpwd |= {"user": role, "password": secret.password(role)}
        if listen:
            if dictionary_file is None:
                raise TransportError("an authenticated hub needs its dictionary file")
            usrpwd["dictionary_file"] = dictionary_file
            cfg["access_control"] = access_control()
        cfg["transport"] = {"auth": {"usrpwd": usrpwd}}
    return cfg


def redacted(cfg: dict) -> str:
    """``cfg`` as JSON without the password (for error messages and logs)."""
    text = json.dumps(cfg)
    pwd = cfg.get("transport", {}).get("auth", {}).get("usrpwd", {}).get("password")
    return text.replace(pwd, "***") if pwd else text


def open_session(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 allow_remote: bool = False, mode: str | None = None, wait: float = 15.0,
                 secret: ArenaSecret | None = None, role: str | None = None):
    """Open a Zenoh session with :func:`session_config` (imports zenoh lazily).

    A client waits up to ``wait`` wall seconds for the session it connects to (processes
    started together come up in any order), then fails with a message naming it. With
    ``secret`` it authenticates as ``role``; a hub writes its dictionary to a private
    temporary file that is removed once the session is open.
    """
    import zenoh

    dictionary = None
    if secret is not None and listen:
        fd, dictionary = tempfile.mkstemp(prefix="learnfly-arena-", suffix=".dict")
        with os.fdopen(fd, "w") as f:
            f.write(_dictionary_text(secret))
    try:
        cfg = session_config(listen, connect, allow_remote, mode=mode, secret=secret,
                             role=role, dictionary_file=dictionary)
        deadline = time.monotonic() + (wait if cfg["mode"] == "client" else 0.0)
        while True:
            try:
                return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))
            except Exception as exc:  # zenoh raises its own ZError
                if time.monotonic() >= deadline:
                    hint = " (is the arena hub, gcs mocap, listening there?" + \
                        (" with the same arena secret?)" if secret is not None else ")")
                    raise TransportError(f"cannot open the Zenoh session {redacted(cfg)}: "
                                         f"{exc}{hint}") from exc
                time.sleep(0.2)
    finally:
        if dictionary is not None:
            os.unlink(dictionary)


def hub_config(listen: Sequence[str], dictionary_file: str) -> dict:
    """The authenticated hub's Zenoh config (what ``gcs mocap --secret`` opens) for
    ``listen``, with its ``user:password`` dictionary in ``dictionary_file``: shipped as
    ``configs/zenoh-hub.json5`` (docs/multi-host.md)."""
    if not listen:
        raise TransportError("the hub needs at least one listen endpoint")
    return {"mode": "peer",
            "listen": {"endpoints": [check_endpoint(e, allow_remote=True) for e in listen]},
            "connect": {"endpoints": []},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "transport": {"auth": {"usrpwd": {"dictionary_file": dictionary_file}}},
            "access_control": access_control()}


def write_dictionary(secret: ArenaSecret, path: str) -> None:
    """The hub's ``user:password`` lines for ``secret`` (mode 0600, never overwritten)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(_dictionary_text(secret))


def _dictionary_text(secret: ArenaSecret) -> str:
    return "".join(f"{r}:{secret.password(r)}\n" for r in ROLES)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m learnfly.transport hub-config --listen EP [--dictionary FILE]`` prints
    the hub's config (JSON5); ``dictionary --secret FILE --out DICT`` writes its
    dictionary."""
    import argparse

    from learnfly.arena_secret import ArenaSecretError, load

    p = argparse.ArgumentParser(prog="python -m learnfly.transport")
    sub = p.add_subparsers(dest="what", required=True)
    hc = sub.add_parser("hub-config", help="print the authenticated hub's Zenoh config")
    hc.add_argument("--listen", action="append", required=True, metavar="ENDPOINT")
    hc.add_argument("--dictionary", default="arena.dict", metavar="FILE",
                    help="the user:password file (default arena.dict)")
    dc = sub.add_parser("dictionary", help="write the hub's user:password file")
    dc.add_argument("--secret", required=True, metavar="FILE")
    dc.add_argument("--out", required=True, metavar="FILE")
    a = p.parse_args(argv)
    try:
        if a.what == "hub-config":
            print("// the learnfly hub (gcs mocap --secret) written out: python -m "
                  "learnfly.transport hub-config\n" + json.dumps(
                      hub_config(a.listen, a.dictionary), indent=2))
        else:
            write_dictionary(load(a.secret), a.out)
    except (TransportError, ArenaSecretError, OSError) as exc:
        print(f"learnfly.transport: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

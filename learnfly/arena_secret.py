"""The arena's secret: one file per arena, from which every process derives its Zenoh
password (issue 15, item 2; the threat model is in docs/arena.md).

``gcs up`` and ``gcs fly --spawn`` write a fresh secret (32 random bytes as 64 hex digits,
mode 0600) to ``<run dir>/arena.secret`` and hand its path to every child (``--secret
FILE``); a process started by hand takes ``--secret FILE`` or the environment variable
``LEARNFLY_ARENA_SECRET`` (a path). The hub (``gcs mocap``) knows every role's password,
each client only its own: ``password = HMAC-SHA256(secret, "learnfly-arena/" + role)``.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path

ENV = "LEARNFLY_ARENA_SECRET"
FILE_NAME = "arena.secret"
ROLES = ("gcs", "fcc", "fcu")  # the clients of the hub; the hub itself has no password
MAX_BYTES = 4096
_HEX = re.compile(r"^[0-9a-fA-F]{64}$")


class ArenaSecretError(ValueError):
    """A secret file that cannot be used (the message names the file and what is wrong)."""


@dataclass(frozen=True)
class ArenaSecret:
    """A loaded secret (``value`` never appears in ``repr``, logs or configs)."""

    path: Path
    value: bytes

    def __repr__(self) -> str:
        return f"ArenaSecret({str(self.path)!r})"

    def password(self, role: str) -> str:
        """The Zenoh password of ``role`` (one of :data:`ROLES`)."""
        if role not in ROLES:
            raise ArenaSecretError(f"arena role {role!r}: must be one of {', '.join(ROLES)}")
        return hmac.new(self.value, f"learnfly-arena/{role}".encode(), hashlib.sha256).hexdigest()


def generate(path: str | Path) -> ArenaSecret:
    """Write a fresh secret to ``path`` (mode 0600, refusing to overwrite) and load it."""
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(32) + "\n")
    return load(path)


def load(path: str | Path) -> ArenaSecret:
    """Read a secret file: 64 hex digits, readable by its owner only (mode 0600 or 0400)."""
    path = Path(path)
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            raise ArenaSecretError(f"arena secret {path}: not a regular file")
        if st.st_mode & 0o077:
            raise ArenaSecretError(f"arena secret {path}: mode {stat.S_IMODE(st.st_mode):04o}"
                                   ", must be readable by its owner only (chmod 600)")
        if st.st_size > MAX_BYTES:
            raise ArenaSecretError(f"arena secret {path}: {st.st_size} bytes, expected 64 hex "
                                   "digits")
        text = path.read_text(encoding="ascii").strip()
    except ArenaSecretError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise ArenaSecretError(f"arena secret {path}: cannot read it ({exc})") from exc
    if not _HEX.match(text):
        raise ArenaSecretError(f"arena secret {path}: expected 64 hex digits (as `gcs up` "
                               "writes)")
    return ArenaSecret(path, bytes.fromhex(text))


def for_run(run_dir: str | Path) -> ArenaSecret:
    """The secret of a spawned arena: ``$LEARNFLY_ARENA_SECRET`` if set (a secret given as a
    file), else a fresh one in ``<run_dir>/arena.secret`` (replacing an older one there)."""
    given = resolve(None)
    if given is not None:
        return given
    path = Path(run_dir) / FILE_NAME
    path.unlink(missing_ok=True)
    return generate(path)


def resolve(path: str | Path | None) -> ArenaSecret | None:
    """The secret of ``path``, else of ``$LEARNFLY_ARENA_SECRET``, else None (an open
    arena)."""
    if path is None:
        path = os.environ.get(ENV) or None
    return None if path is None else load(path)


def add_secret_option(parser) -> None:
    """The ``--secret FILE`` option of every arena process (default ``$LEARNFLY_ARENA_SECRET``;
    neither: an open arena, as before issue 15)."""
    parser.add_argument("--secret", default=None, metavar="FILE",
                        help=f"the arena secret file (authenticated Zenoh; default ${ENV}, "
                             "else an open arena)")


__all__ = ["ENV", "FILE_NAME", "ROLES", "ArenaSecret", "ArenaSecretError", "generate", "load",
           "add_secret_option", "for_run", "resolve"]

"""Free ports for every test that opens one (issue 14, item 6); the fixture is in
``tests/conftest.py``.

The multi-process tests used to derive their ports from fixed instance numbers (11-93), so
two suites on one host collided. Now every port a test or its children bind comes from the
OS: :func:`free_port` binds port 0 on 127.0.0.1, reads the port the kernel picked and closes
the socket; the ports handed out in this pytest process are remembered so that two requests
never get the same one. (The window between the probe and the child's bind is the usual
race of this technique; the kernel picks ephemeral ports at random, so two suites do not
walk the same sequence.)

:class:`ArenaPorts` is one vehicle's set: the Zenoh hub (TCP), the API link (fcu-sim sends
to ``api``, binds ``api_bind``; MAVSDK / the FCC listen on ``api``) and the GCS link
(``gcs`` where QGroundControl / the test listens, ``gcs_bind`` where fcu-sim binds).
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

_GIVEN: set[tuple[int, int]] = set()  # (socket type, port) handed out in this process


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 that the OS says is free for ``kind`` (UDP by default), never
    one returned before in this process."""
    for _ in range(64):
        with socket.socket(socket.AF_INET, kind) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if (kind, port) not in _GIVEN:
            _GIVEN.add((kind, port))
            return port
    raise RuntimeError("free_port: the OS returned 64 ports already handed out")


@dataclass(frozen=True)
class ArenaPorts:
    """One vehicle's ports (all probed free): see the module docstring."""

    zenoh: int
    api: int
    api_bind: int
    gcs: int
    gcs_bind: int

    @classmethod
    def probe(cls) -> ArenaPorts:
        return cls(zenoh=free_port(socket.SOCK_STREAM), api=free_port(), api_bind=free_port(),
                   gcs=free_port(), gcs_bind=free_port())

    @property
    def endpoint(self) -> str:
        """The Zenoh hub's endpoint."""
        return f"tcp/127.0.0.1:{self.zenoh}"

    def fcu_args(self, api: bool = True, gcs: bool = True) -> list[str]:
        """fcu-sim's MAVLink port options (``api``/``gcs`` False: leave ``--api-port`` /
        ``--gcs-port`` to the caller)."""
        out = ["--api-bind-port", str(self.api_bind), "--gcs-bind-port", str(self.gcs_bind)]
        return (["--api-port", str(self.api)] if api else []) + out + \
            (["--gcs-port", str(self.gcs)] if gcs else [])

    def launcher_kw(self) -> dict:
        """:class:`gcs.launcher.Launcher` keywords that put the arena on these ports."""
        return {"zenoh": self.endpoint, "api_port": self.api,
                "fcu_extra": self.fcu_args(api=False)}

    def gcs_args(self) -> list[str]:
        """``gcs fly|transfer|up --spawn`` options that put the whole arena on these ports
        (``gcs --api-port`` gives fcu-sim and the FCC the API port)."""
        opts = self.fcu_args(api=False)
        return ["--zenoh-port", str(self.zenoh), "--api-port", str(self.api),
                *(f"--fcu-arg={k}={v}" for k, v in zip(opts[::2], opts[1::2], strict=True))]


def zenoh_endpoint() -> str:
    """A Zenoh endpoint on a free TCP port of 127.0.0.1."""
    return f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"

"""Tests that cannot collide (issue 14, item 6): every port comes from the OS.

``free_port`` hands out bindable, distinct ports; and no test derives a port from a fixed
instance number any more (the old ``14540 + i``, ``7447 + i``, ... arithmetic, and fixed
Zenoh endpoints), so two suites on one host never meet on a port.
"""

from __future__ import annotations

import re
import socket
from pathlib import Path

from tests.ports import ArenaPorts, free_port

TESTS = Path(__file__).resolve().parent
# a base port of the SITL scheme plus an offset, or a literal loopback endpoint / port
FIXED = re.compile(r"\b(14540|14550|14580|14700|15500|18570|7447|79\d\d)\s*\+|"
                   r"127\.0\.0\.1:\d{4,5}\b|\(\"127\.0\.0\.1\", \d{4,5}\)")
ALLOWED = {"fcu_sim/mavlink/test_core.py",  # session_config() checks: nothing is opened
           "fcu_sim/mavlink/test_process.py",  # the same: a refused wildcard endpoint
           "fcu_sim/mavlink/mav.py"}  # Client's default for use by hand (tests pass port=)


def test_free_ports_are_distinct_and_bindable():
    udp = [free_port() for _ in range(20)]
    tcp = [free_port(socket.SOCK_STREAM) for _ in range(5)]
    assert len(set(udp)) == 20 and len(set(tcp)) == 5
    for port, kind in [(p, socket.SOCK_DGRAM) for p in udp] + \
            [(p, socket.SOCK_STREAM) for p in tcp]:
        with socket.socket(socket.AF_INET, kind) as s:
            s.bind(("127.0.0.1", port))
    ports = ArenaPorts.probe()
    args = ports.gcs_args()
    assert args[:4] == ["--zenoh-port", str(ports.zenoh), "--api-port", str(ports.api)]
    assert f"--fcu-arg=--gcs-bind-port={ports.gcs_bind}" in args


def test_no_test_uses_a_fixed_port():
    hits = []
    for path in sorted(TESTS.rglob("*.py")):
        rel = path.relative_to(TESTS).as_posix()
        if rel in ALLOWED or rel == "test_ports.py":
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if FIXED.search(line):
                hits.append(f"tests/{rel}:{n}: {line.strip()}")
    assert not hits, "fixed ports (take them from tests.ports):\n" + "\n".join(hits)

"""The arena on three hosts (issue 17, item 2): three network namespaces, one per machine,
joined by veth links to a bridge in a fourth (the switch), each on its own private address.
``gcs mocap`` (with ``gcs fly``, the GCS PC), ``fcu-sim`` and ``fcc`` run each in its own
namespace (``ip netns exec``) with ``--allow-remote`` and the arena secret, and fly one
lockstep S-ILC trial. Lockstep makes the trial independent of the transport, so its e_pos
must equal, bit for bit, the same trial flown by the same processes on loopback.

No traffic leaves the namespaces: they have no route but their subnet, no device of theirs
is in the host's namespace, the sockets of the arena are bound inside them and none on the
host, and the switch's ports carried the arena's traffic (byte counters).

Needs root and ``ip`` (iproute2); skipped with the reason otherwise.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from gcs.flightlog.reader import iteration_records
from gcs.launcher import Launcher
from learnfly import arena_secret
from tests.ports import ArenaPorts

REPO = Path(__file__).resolve().parents[2]
SEED = 4
SUBNET = "10.231.97"  # private; the namespaces are new per run, so parallel runs never meet
HOSTS = {"mocap": f"{SUBNET}.1", "fcu": f"{SUBNET}.2", "fcc": f"{SUBNET}.3"}
IP = shutil.which("ip") or "/usr/sbin/ip"


def _ip(*args: str) -> str:
    out = subprocess.run([IP, *args], capture_output=True, text=True, timeout=10)
    if out.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout


class Arena3:
    """Three namespaces ``<tag>-mocap|fcu|fcc`` on a bridge in ``<tag>-sw``; removed on
    :meth:`close` (deleting a namespace deletes its veth ends and the bridge)."""

    def __init__(self):
        self.tag = f"lf{secrets.token_hex(3)}"  # unique per run: interface names <= 15 chars
        self.sw = f"{self.tag}-sw"
        self.ns = {role: f"{self.tag}-{role}" for role in HOSTS}
        self.ports = {role: f"s{self.tag}{i}" for i, role in enumerate(HOSTS)}  # switch side
        self.devs = {role: f"v{self.tag}{i}" for i, role in enumerate(HOSTS)}
        self.made: list[str] = []

    def open(self) -> Arena3:
        for ns in (self.sw, *self.ns.values()):
            _ip("netns", "add", ns)
            self.made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", self.sw, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.sw, "link", "set", "br0", "up")
        for role, ns in self.ns.items():  # made in the switch: never a device on the host
            _ip("-n", self.sw, "link", "add", self.ports[role], "type", "veth", "peer", "name",
                self.devs[role], "netns", ns)
            _ip("-n", self.sw, "link", "set", self.ports[role], "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"{HOSTS[role]}/24", "dev", self.devs[role])
            _ip("-n", ns, "link", "set", self.devs[role], "up")
        return self

    def close(self) -> None:
        for ns in reversed(self.made):
            subprocess.run([IP, "netns", "del", ns], capture_output=True, timeout=10)

    def prefix(self, role: str) -> list[str]:
        return [IP, "netns", "exec", self.ns[role]]

    def switch_bytes(self) -> dict[str, int]:
        """Bytes each switch port forwarded (rx + tx)."""
        links = json.loads(_ip("-n", self.sw, "-j", "-s", "link", "show"))
        st = {lk["ifname"]: lk["stats64"] for lk in links}
        return {role: st[p]["rx"]["bytes"] + st[p]["tx"]["bytes"]
                for role, p in self.ports.items()}

    def routes(self, role: str) -> list[str]:
        return [r["dst"] for r in json.loads(_ip("-n", self.ns[role], "-j", "route", "show"))]

    def sockets(self, role: str | None) -> str:
        """``ss`` of the namespace of ``role`` (None: the host's)."""
        cmd = (["ss"] if role is None else [*self.prefix(role), "ss"]) + ["-Hantu"]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=10).stdout


@pytest.fixture
def arena3():
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    if shutil.which("ip") is None and not Path(IP).exists():
        pytest.skip("no `ip` (iproute2) to make network namespaces")
    a = Arena3()
    try:
        a.open()
    except (RuntimeError, OSError) as exc:
        a.close()
        pytest.skip(f"cannot make network namespaces here: {exc}")
    try:
        yield a
    finally:
        a.close()


def _mission(tmp: Path) -> Path:
    data = yaml.safe_load((REPO / "missions" / "eight_antx_silc.yaml").read_text())
    data["learning"]["iterations"] = 1  # one trial: the comparison needs no learning
    path = tmp / "one_trial.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _fly(run: Path, mission: Path, ports: ArenaPorts, secret: Path, hosts: dict[str, str],
         arena: Arena3 | None, during=None) -> tuple[float, float]:
    """One lockstep trial by hand: the three processes (in their namespaces if ``arena``),
    then ``gcs fly --lockstep`` beside the hub. Returns (e_pos of j = 0, wall seconds)."""
    run.mkdir()
    remote = arena is not None
    endpoint = f"tcp/{hosts['mocap']}:{ports.zenoh}"
    launcher = Launcher(run, "antx", seed=SEED, lockstep=True, zenoh=endpoint,
                        api_port=ports.api, fcu_extra=ports.fcu_args(api=False),
                        fcu_host=hosts["fcu"], fcc_host=hosts["fcc"], allow_remote=remote,
                        secret=secret,
                        prefix={} if arena is None else {"mocap": arena.prefix("mocap"),
                                                         "fcu_sim": arena.prefix("fcu"),
                                                         "fcc": arena.prefix("fcc")})
    cmd = [*(arena.prefix("mocap") if remote else []), sys.executable, "-m", "gcs.cli", "fly",
           str(mission), "--lockstep", "--zenoh", endpoint, "--secret", str(secret),
           "--seed", str(SEED), "--out", str(run / "gcs"), *(["--allow-remote"] * remote)]
    w0 = time.monotonic()
    try:
        launcher.start()
        out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=150)
        print(out.stdout[-600:])
        logs = "".join(f"\n--- {c.name}:\n{c.log_path.read_text()[-1500:]}"
                       for c in launcher.children)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:] + logs
        if during is not None:
            during()  # the children are still up: their sockets are bound
    finally:
        launcher.stop()
    wall = time.monotonic() - w0
    (stop,) = [r for r in iteration_records(run / "gcs" / "run.mcap") if r.phase == "stop"]
    return stop.e_pos, wall


@pytest.mark.timeout(300)
def test_lockstep_trial_across_three_namespaces_equals_loopback(tmp_path, arena3):
    t0 = time.monotonic()
    mission = _mission(tmp_path)
    secret = arena_secret.generate(tmp_path / "arena.secret").path
    ports = ArenaPorts.probe()
    for role in HOSTS:  # the only way out of a namespace is its own subnet
        assert arena3.routes(role) == [f"{SUBNET}.0/24"], role
    host_devs = {lk["ifname"] for lk in json.loads(_ip("-j", "link", "show"))}
    assert not host_devs & {*arena3.devs.values(), *arena3.ports.values()}
    before = arena3.switch_bytes()

    def sockets_inside_only() -> None:
        expect = {"mocap": f"{HOSTS['mocap']}:{ports.zenoh}",
                  "fcu": f"{HOSTS['fcu']}:{ports.api_bind}",
                  "fcc": f"{HOSTS['fcc']}:{ports.api}"}
        for role, addr in expect.items():
            assert addr in arena3.sockets(role), (role, addr)
        host = arena3.sockets(None)
        for port in (ports.zenoh, ports.api, ports.api_bind):
            assert f":{port} " not in host, f"port {port} bound on the host:\n{host}"

    e_ns, wall_ns = _fly(tmp_path / "netns", mission, ports, secret, HOSTS, arena3,
                         during=sockets_inside_only)
    moved = {r: arena3.switch_bytes()[r] - before[r] for r in HOSTS}
    print(f"switch ports carried {moved} bytes")
    # fcu-sim's truth (250 Hz) and API link, the FCC's poses in and MAVLink out, the hub's
    # fan-out: each machine moved megabytes over its veth, not a few ARP/ND frames
    assert all(b > 1_000_000 for b in moved.values()), moved
    loop = dict.fromkeys(HOSTS, "127.0.0.1")
    e_lo, wall_lo = _fly(tmp_path / "loopback", mission, ArenaPorts.probe(), secret, loop, None)
    print(f"e_pos j = 0: three namespaces {e_ns!r} m ({wall_ns:.1f} s wall), loopback "
          f"{e_lo!r} m ({wall_lo:.1f} s wall); test {time.monotonic() - t0:.1f} s")
    assert e_ns == e_lo  # lockstep: the same trial whatever carries the messages
    assert 0.3 < e_ns < 1.2  # the first trial of the eight (81.9 cm at seed 4)


def test_allow_remote_without_a_secret_is_refused_in_one_line():
    """Every CLI refuses ``--allow-remote`` on an open arena (exit 2, one line)."""
    env = {k: v for k, v in os.environ.items() if k != arena_secret.ENV}
    for argv in (["fcu_sim", "--allow-remote"], ["fcc.process", "--allow-remote"],
                 ["gcs.cli", "mocap", "--allow-remote"],
                 ["gcs.cli", "fly", "missions/eight_antx_silc.yaml", "--allow-remote",
                  "--zenoh", f"tcp/{SUBNET}.1:{ArenaPorts.probe().zenoh}"]):
        out = subprocess.run([sys.executable, "-m", *argv], cwd=REPO, capture_output=True,
                             text=True, timeout=60, env=env)
        # argparse's usage lines, then the one line of the refusal
        said = [ln for ln in out.stderr.splitlines() if not ln.startswith(("usage:", " "))]
        assert out.returncode == 2, (argv, out.stderr)
        assert len(said) == 1 and "need the arena secret" in said[0], (argv, out.stderr)


def test_remote_endpoint_needs_the_flag_and_names_it():
    env = {k: v for k, v in os.environ.items() if k != arena_secret.ENV}
    endpoint = f"tcp/{SUBNET}.1:{ArenaPorts.probe().zenoh}"  # nothing is opened
    out = subprocess.run([sys.executable, "-m", "fcc.process", "--zenoh-connect", endpoint],
                         cwd=REPO, capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 2 and "--allow-remote" in out.stderr.splitlines()[-1]

"""``fcu-sim``: the FCU simulator as a process -- a PX4 SITL stand-in that MAVSDK,
QGroundControl and MAVProxy fly.

The shell around the in-process :class:`fcu_sim.harness.Simulation`: it paces sim time at
``--speed`` × wall time, polls the MAVLink links and runs the endpoint core every 4 ms of
sim time (a sim task, so messages act at sim instants) and, free-running, at the next
physics step after a datagram arrives (it waits on the sockets), publishes the world truth on
Zenoh at 250 Hz and the FCU telemetry at ``--telemetry-hz`` of sim time
(:mod:`fcu_sim.zenoh_out`), logs on stderr and shuts down cleanly on SIGINT / SIGTERM.
The options are :mod:`fcu_sim.options`. See ``docs/fcu_sim.md``.
"""

from __future__ import annotations

import argparse
import logging
import math
import select
import signal
import sys
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from fcu_sim import options
from fcu_sim.lockstep import LockstepClock
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from fcu_sim.mavlink.link import LinkError, UdpLink
from fcu_sim.mavlink.signing import SigningKeyError, load_key
from fcu_sim.telemetry_digest import digest
from fcu_sim.ulog_recorder import default_log_dir
from fcu_sim.zenoh_out import ZenohOut
from learnfly import lockstep as ls
from learnfly.px4 import LandedState
from learnfly.supervision import OrphanExit, ParentWatch

log = logging.getLogger("fcu-sim")
IO_PERIOD = ls.IO_PERIOD  # s of sim time: link polling, telemetry, truth (250 Hz)
MAX_CHUNK = 0.02  # s of sim time stepped between two looks at the wall clock
SLIP_WALL = 0.25  # s: when the sim is this far behind real time, stop trying to catch up
GRACE_WALL = 1.0  # s of wall after start in which falling behind is not reported


@dataclass
class Pacer:
    """Real-time pacing: sim time = speed × wall time; records what it could not keep."""

    speed: float
    wall0: float = 0.0
    sim0: float = 0.0
    slips: int = 0
    slipped_wall: float = 0.0
    max_lag_wall: float = 0.0
    last_warning: float = -math.inf
    history: list = field(default_factory=list)

    def start(self, wall: float, sim_t: float) -> None:
        self.wall0, self.sim0 = wall, sim_t

    def lag(self, wall: float, sim_t: float) -> float:
        """How far sim time is behind its target, in sim seconds (negative: ahead)."""
        return self.sim0 + self.speed * (wall - self.wall0) - sim_t

    def slip(self, wall: float, sim_t: float) -> float:
        """Give up catching up: re-anchor to now. Returns the wall time given up."""
        lost = self.lag(wall, sim_t) / self.speed
        self.slips += 1
        self.slipped_wall += lost
        self.start(wall, sim_t)
        return lost


class FcuSimProcess:
    """One ``fcu-sim``: :meth:`setup`, :meth:`run` until stopped, :meth:`close`."""

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.stop = False
        self.sim = None
        self.links: dict[str, UdpLink] = {}
        self.endpoint: Endpoint | None = None
        self.zenoh: ZenohOut | None = None
        self.sysid = options.sysid(args)
        self.lockstep: LockstepClock | None = None
        self.pacer: Pacer | None = None
        self.name = options.vehicle_name(args)

    # ---- set-up -----------------------------------------------------------------------
    def setup(self) -> None:
        from fcu_sim.harness import Simulation, compile_kernels
        from fcu_sim.vehicle import start_state
        from learnfly.px4 import ParamError

        a = self.args
        took = compile_kernels(a.vehicle)  # before the real-time loop: no mid-flight stall
        log.info("kernels ready in %.1f s (compiled once, then cached)", took)
        self.sim = Simulation.create(a.vehicle, a.profile, seed=a.seed, noise=not a.no_noise,
                                     setpoint_delay=options.setpoint_delay(a),
                                     x0=start_state(*a.start))
        params = self.sim.params
        if not a.no_geofence:
            self.sim.commander.geofence = a.arena
            params.set("GF_ACTION", 2, source="fcu-sim arena default")  # hold, then land
        for name, value in a.param:
            try:
                params.set(name, value, source="--param")
            except ParamError as exc:
                raise SystemExit(f"fcu-sim: error: {exc}") from exc
        key = load_key(a.signing_key) if a.signing_key else None
        i = a.instance
        api = UdpLink("api", "onboard", (a.bind, a.api_bind_port or 14580 + i),
                      (a.api_host, a.api_port or 14540 + i), self.sysid)
        self.links["api"] = api
        if a.onboard_port is not None:  # PX4 SITL's onboard link (gcs up: the FCC's)
            self.links["onboard"] = UdpLink("onboard", "onboard",
                                            (a.bind, a.onboard_bind_port or 14280 + i),
                                            (a.api_host, a.onboard_port), self.sysid)
        if not a.no_gcs_link:
            self.links["gcs"] = UdpLink("gcs", "gcs", (a.bind, a.gcs_bind_port or 18570 + i),
                                        (a.gcs_host, a.gcs_port), self.sysid, signing_key=key)
        for link in self.links.values():
            link.open()
            log.info("%s link: bound udp %s:%d, sending to %s:%d%s", link.name,
                     *link.bind_addr, *link.remote, " (signed)" if link.checker else "")
        log_dir = None if a.log_dir == "none" else a.log_dir or default_log_dir(self.sysid)
        cfg = EndpointConfig(sysid=self.sysid, instance=i, origin=a.origin, vision=a.vision,
                             log_dir=None if log_dir is None else str(log_dir))
        self.endpoint = Endpoint(self.sim, cfg, {n: lk.kind for n, lk in self.links.items()})
        if not a.no_zenoh:
            connect = a.zenoh_connect if a.zenoh_connect is not None else \
                ["tcp/127.0.0.1:7447"] if not a.zenoh_listen else []
            self.zenoh = ZenohOut(self.name, a.zenoh_listen, connect, a.telemetry_hz > 0,
                                   secret=a.secret, allow_remote=a.allow_remote)
            self.zenoh.start()
        if a.lockstep:
            self._start_lockstep()  # from t = 0, as the in-process arena
        else:
            # warm up before real time starts: the jitted physics and the loops' first
            # calls compile, and pymavlink builds its packers, in the first ~0.1 s
            self.sim.run(0.3)
            warm = mav.MAVLink(None, self.sysid, 1)
            for _, msg in self.endpoint.periodic(self.sim.t, time.time()):
                msg.pack(warm)
            for sched in self.endpoint.schedules.values():
                sched.next_due = dict.fromkeys(sched.next_due, self.sim.t)
        self.sim.add_task(IO_PERIOD, self._io_tick, "mavlink")
        if self.zenoh is not None and a.telemetry_hz > 0:
            self.sim.add_task(1.0 / a.telemetry_hz, self._telemetry_tick, "telemetry")

    def _start_lockstep(self) -> None:
        if self.zenoh is None:
            raise ValueError("--lockstep needs Zenoh (drop --no-zenoh)")
        end = time.monotonic() + 30.0
        while self.zenoh.session is None:
            if time.monotonic() > end or self.stop:
                raise ValueError("--lockstep: no Zenoh session within 30 s (is the hub, gcs "
                                 "mocap, running?)")
            time.sleep(0.05)

        def handle(msg, name: str, t: float) -> None:
            self._send(self.endpoint.handle(msg, name, t, time.time()))

        fcc_link = self.links.get("onboard", self.links["api"])  # the link the FCC is on
        self.lockstep = LockstepClock(self.zenoh.session, self.name, fcc_link, handle,
                                      stopping=lambda: self.stop)
        log.info("lockstep: waiting for the GCS's grants on %s", ls.GRANT_KEY)

    # ---- the 250 Hz I/O task (runs inside the sim, at sim instants) ---------------------
    def _send(self, out) -> None:
        for link_name, msg in out:
            if msg.get_type() == "STATUSTEXT" and msg.chunk_seq == 0:
                log.info("STATUSTEXT[%d] %s", msg.severity, _text(msg.text))
            targets = self.links.values() if link_name is None else (self.links[link_name],)
            for link in targets:
                link.send(msg)

    def _io_tick(self, sim, t: float) -> None:
        wall = time.time()
        ep = self.endpoint
        self._receive(t, wall)
        self._send(ep.periodic(t, wall))
        while ep.events:
            log.info("%s", ep.events.pop(0))
        if self.zenoh is not None:
            self.zenoh.publish_truth(t, sim)
        if self.lockstep is not None:
            self.lockstep.exchange(t, round(t * 1e3))

    def _receive(self, t: float, wall: float) -> None:
        """Handle every message waiting on the links at sim time ``t``."""
        ep = self.endpoint
        for name, link in self.links.items():
            for msg in link.poll():
                try:
                    out = ep.handle(msg, name, t, wall)
                except Exception:  # a bug in a handler must not stop the autopilot
                    ep.counters["handler_exceptions"] += 1
                    if ep.counters["handler_exceptions"] <= 3:
                        log.exception("handling %s from the %s link", msg.get_type(), name)
                    continue
                self._send(out)

    def _telemetry_tick(self, sim, t: float) -> None:
        if self.zenoh.telemetry_ready:
            self.zenoh.publish_telemetry(t, digest(sim.autopilot) | self._pacing())

    def _pacing(self) -> dict:
        """What trial health needs of this process (free-running): the pacing slips so far
        and the p99 of the last 100 capture -> fusion latencies of external vision."""
        lat = list(self.endpoint.vision_latency)[-100:]
        p99 = sorted(lat)[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None
        return {"pacing_slips": self.pacer.slips if self.pacer is not None else 0,
                "fusion_latency_p99": p99}

    # ---- real-time loop -----------------------------------------------------------------
    def run(self) -> int:
        a = self.args
        sim = self.sim
        pacer = self.pacer = Pacer(a.speed)
        wall_start, cpu_start = time.monotonic(), time.process_time()
        pacer.start(wall_start, sim.t)
        sim_start = sim.t
        log.info("running %s (sysid %d) at speed %g", a.vehicle, self.sysid, a.speed)
        end = math.inf if a.duration is None else sim.t + a.duration
        parent = ParentWatch(a.parent_pid) if a.parent_pid is not None else None
        orphan, next_look = OrphanExit(), 0.0
        if self.lockstep is not None:
            self._run_lockstep(end, parent, orphan)
            pacer.start(time.monotonic(), sim.t)  # released: free-running from here on
        socks = [lk.sock for lk in self.links.values() if lk.sock is not None]
        while not self.stop and sim.t < end - 1e-9:
            now = time.monotonic()
            if parent is not None and now >= next_look:
                next_look = now + 0.25
                if parent.gone() and self._orphan_done(orphan, now, parent.pid):
                    break
            lag = pacer.lag(now, sim.t)
            if lag >= sim.dt:
                sim.run(min(lag, MAX_CHUNK, end - sim.t))
                if lag / a.speed > SLIP_WALL and now - wall_start < GRACE_WALL:
                    pacer.start(time.monotonic(), sim.t)  # start-up: re-anchor silently
                elif lag / a.speed > SLIP_WALL:
                    lost = pacer.slip(time.monotonic(), sim.t)
                    if now - pacer.last_warning > 5.0:
                        pacer.last_warning = now
                        achieved = (sim.t - sim_start) / max(1e-9, now - wall_start)
                        log.warning("cannot keep up with --speed %g: %.2f s of wall time "
                                    "behind (achieved %.2fx so far, %d slips); sim time now "
                                    "runs slower than requested", a.speed, lost, achieved,
                                    pacer.slips)
            else:
                # wait for the next physics step or a datagram, whichever comes first, and
                # take a datagram's messages at the next physics step (issue 14 item 5)
                wait = min(-lag / a.speed, 0.002) if lag < 0 else 0.0005
                if select.select(socks, [], [], wait)[0]:
                    self._receive(sim.t, time.time())
        wall = time.monotonic() - wall_start
        cpu = time.process_time() - cpu_start
        sim_time = sim.t - sim_start
        achieved = sim_time / max(wall, 1e-9)
        keeps_up = pacer.slips == 0
        log.info("summary: sim %.2f s in wall %.2f s: achieved speed %.3f (requested %g), "
                 "slips %d (%.2f s wall), keeps_up %s, cpu %.2f s (%.0f%% of one core), "
                 "truth messages %d, telemetry messages %d", sim_time, wall, achieved, a.speed,
                 pacer.slips, pacer.slipped_wall, keeps_up, cpu, 100 * cpu / max(wall, 1e-9),
                 *(self.zenoh.counts.values() if self.zenoh else (0, 0)))
        ep_counts = dict(self.endpoint.counters)
        log.info("summary: endpoint %s", ep_counts)
        lat = sorted(self.endpoint.vision_latency)
        if lat:
            log.info("summary: vision capture->fusion latency p50 %.1f ms, p99 %.1f ms, max "
                     "%.1f ms (%d samples, sim time; min %.1f ms)", 1e3 * lat[len(lat) // 2],
                     1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))], 1e3 * lat[-1],
                     len(lat), 1e3 * lat[0])
        for link in self.links.values():
            log.info("summary: %s link %s%s", link.name, dict(link.counters),
                     f" signing {link.signing_counters}" if link.checker else "")
        return 0

    def _run_lockstep(self, end: float, parent, orphan: OrphanExit) -> None:
        """Run to each granted horizon and say so; return when released or stopped."""
        sim, clock = self.sim, self.lockstep
        w0, t0 = time.monotonic(), sim.t
        while not self.stop and sim.t < end - 1e-9:
            if parent is not None and parent.gone() and \
                    self._orphan_done(orphan, time.monotonic(), parent.pid):
                self.stop = True
                break
            horizon = clock.horizon(sim.t)
            if horizon is None:
                clock.announce(sim.t, **self.zenoh.counts)  # ready, or waiting
                continue
            if not math.isfinite(horizon):
                break
            sim.run(min(horizon, end) - sim.t)
            clock.announce(sim.t, **self.zenoh.counts)
        wall = time.monotonic() - w0
        log.info("lockstep: sim %.2f s in wall %.2f s (%.1fx real time), %d ticks, %.2f s "
                 "waiting for the fcc", sim.t - t0, wall, (sim.t - t0) / max(wall, 1e-9),
                 clock.ticks, clock.wait_wall)

    def _orphan_done(self, orphan: OrphanExit, wall: float, pid: int) -> bool:
        """The spawning gcs is gone: exit once the vehicle is disarmed on the ground (the
        FCC lands it, or the FCU's own failsafes do), at the latest after
        ``orphan.max_wall``."""
        first = math.isnan(orphan.since)
        grounded = not self.sim.armed and self.sim.landed_state == LandedState.ON_GROUND
        if first:
            log.warning("the gcs that started this fcu-sim (pid %d) is gone: exiting once the "
                        "vehicle is disarmed on the ground", pid)
        done = orphan.update(wall, grounded)
        if done:
            log.warning("exiting: the gcs is gone and %s", "the vehicle is disarmed on the "
                        "ground" if grounded else f"{orphan.max_wall:g} s of wall time passed")
        return done

    def close(self) -> None:
        self.stop = True
        if self.endpoint is not None:
            self.endpoint.close()
        for link in self.links.values():
            link.close()
        if self.lockstep is not None:
            self.lockstep.close()
        if self.zenoh is not None:
            self.zenoh.close()


def _text(raw) -> str:
    if isinstance(raw, bytes | bytearray):
        return raw.decode("utf-8", errors="replace").rstrip("\x00")
    return str(raw)


def main(argv: list[str] | None = None) -> int:
    """The ``fcu-sim`` console script; returns the exit code (0, 1 or 2, see the docs)."""
    args = options.parse(argv)
    logging.basicConfig(stream=sys.stderr, level=args.log_level,
                        format=f"%(asctime)s fcu-sim[{args.instance}] %(levelname)s "
                               "%(message)s")
    proc = FcuSimProcess(args)

    def on_signal(signum, frame):  # noqa: ARG001
        log.info("signal %s: shutting down", signal.Signals(signum).name)
        proc.stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        proc.setup()
        return proc.run()
    except (LinkError, SigningKeyError) as exc:
        print(f"fcu-sim: error: {exc.args[-1] if isinstance(exc, LinkError) else exc}",
              file=sys.stderr)
        return 1
    except FileNotFoundError as exc:
        print(f"fcu-sim: error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:  # config errors (vehicle, params, zenoh endpoints)
        print(f"fcu-sim: error: {exc}", file=sys.stderr)
        return 1
    finally:
        proc.close()


if __name__ == "__main__":
    sys.exit(main())

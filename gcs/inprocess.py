"""The whole arena in one process: fcu_sim's simulation and MAVLink endpoint, the GCS mocap
emulator and the FCC core wired together on sim time (docs/architecture.md, principle 1: one
code path, two ways to run it).

Every hop goes through the encoding its transport uses, so that a lockstep run of the three
processes (:mod:`learnfly.lockstep`) flies exactly these trials:

* world truth and mocap poses through their Zenoh payloads (float32 fields,
  :mod:`learnfly.payloads`), GCS commands and FCC status through their JSON messages;
* the FCC's actions become the MAVLink messages MAVSDK sends (:class:`fcc.mavlink_fcu.
  MavlinkFcu`), packed and parsed by pymavlink, and go to fcu-sim's own
  :class:`fcu_sim.mavlink.endpoint.Endpoint` (its validation, its set-point delay, its
  commands); the endpoint's telemetry and replies travel back the same way and are the
  FCC's only view of the FCU.

The order inside each :data:`learnfly.lockstep.IO_PERIOD` tick is the lockstep order:
the FCU's telemetry of the tick, the truth to the cameras, the GCS's commands, the mocap
frames, the FCC's step and its messages to the FCU, handled at the tick.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from fcc.controllers import VehicleModel
from fcc.core import FccConfig, FccCore, Geofence
from fcc.mavlink_fcu import MavlinkFcu
from fcu_sim.geofence import Geofence as FcuGeofence
from fcu_sim.harness import Simulation
from fcu_sim.mavlink.endpoint import Endpoint, EndpointConfig
from fcu_sim.mavlink.geodetic import GeodeticOrigin
from fcu_sim.telemetry_digest import digest
from fcu_sim.vehicle import load_vehicle, start_state
from gcs.arena import Arena, load_arena
from gcs.mocap import MocapEmulator, MocapPose, TruthSample
from learnfly import commands as cmds
from learnfly import lockstep
from learnfly import messages as msg
from learnfly.payloads import encode_truth

FCC_SYSID, FCC_COMPID = 1, 191  # MAVSDK as a companion computer


class MavlinkWire:
    """Pack and parse with pymavlink, as a UDP link does (float32 fields, the same
    decoder): ``through(messages)`` gives what the other end receives."""

    def __init__(self, sysid: int, compid: int):
        self._packer = mav.MAVLink(None, sysid, compid)
        self._decoder = mav.MAVLink(None, 0, 0)
        self._decoder.robust_parsing = True

    def through(self, messages) -> list:
        out = []
        for m in messages:
            try:
                got = self._decoder.decode(bytearray(m.pack(self._packer)))
            except Exception:  # noqa: BLE001 - unpackable: lost on the wire, as over UDP
                continue
            if got is not None and got.get_type() != "BAD_DATA":
                out.append(got)
        return out


def through_truth(t: float, truth) -> TruthSample:
    """The world truth as the cameras receive it (``world.truth``, float32)."""
    m = msg.decode_truth(encode_truth(t, truth.position, truth.quaternion, truth.velocity,
                                      truth.rates, truth.on_ground, False))
    return TruthSample(m["t"], np.array(m["position"]), np.array(m["quaternion"]))


def through_pose(f: MocapPose) -> MocapPose:
    """A mocap frame as the FCC and the GCS receive it (``mocap.pose``, float32)."""
    m = msg.decode_mocap(msg.encode_mocap(f.capture_time, f.position, f.quaternion,
                                          f.tracking_valid))
    return MocapPose(f.body, m["capture_time"], np.array(m["position"]),
                     np.array(m["quaternion"]), bool(m["valid"]))


class InProcessArena:
    """One vehicle in the arena, all cores in-process. ``command(cmd)`` talks to the FCC
    as the GCS does (it acts at the FCC's next tick); ``run(seconds)`` advances sim time.
    ``statuses`` holds the FCC's status messages ((t, dict), every
    :data:`learnfly.lockstep.STATUS_TICKS` ticks), ``frames`` the mocap frames the GCS saw."""

    TICK = lockstep.IO_PERIOD

    def __init__(self, vehicle: str = "antx", arena: Arena | str = "flyart", seed: int = 0,
                 profile: str | None = None, fcc: FccConfig | None = None, sysid: int = 1,
                 start: tuple[float, float] = (0.0, 0.0),
                 perturb: Mapping[str, Any] | None = None):
        """``perturb``: body scale factors for the simulated vehicle only
        (:meth:`fcu_sim.vehicle.Vehicle.perturbed`, ``gcs sweep``); the FCC keeps the
        nominal model."""
        self.arena = load_arena(arena) if isinstance(arena, str) else arena
        self.sim = Simulation(load_vehicle(vehicle, profile).perturbed(**(perturb or {})),
                              seed=seed, x0=start_state(*start))
        self.sim.commander.geofence = FcuGeofence.arena()  # as fcu-sim by default
        self.sim.params.set("GF_ACTION", 2, source="fcu-sim arena default")
        origin = GeodeticOrigin(self.arena.lat_deg, self.arena.lon_deg, self.arena.alt_m)
        self.endpoint = Endpoint(self.sim, EndpointConfig(sysid=sysid, origin=origin,
                                                          vision="mavlink"),
                                 {"api": "onboard"})
        self.fcu = MavlinkFcu(sysid, 1)
        self._up = MavlinkWire(FCC_SYSID, FCC_COMPID)  # FCC -> FCU
        self._down = MavlinkWire(sysid, 1)  # FCU -> FCC
        body = next((b for b, v in self.arena.bodies.items() if v == vehicle), vehicle)
        self.mocap = MocapEmulator(self.arena.mocap, [body], seed=seed + 1)
        self.fcc = FccCore(fcc or FccConfig(vehicle, body,
                                            model=VehicleModel.load(vehicle, profile),
                                            fence=Geofence(self.arena.north, self.arena.east,
                                                           self.arena.down)))
        self.body = body
        self.gcs_alive = True  # the GCS heartbeats every 0.1 s while this is True
        self.frames: list[MocapPose] = []  # the mocap frames the GCS saw (it runs the cameras)
        self.statuses: deque[tuple[float, dict]] = deque(maxlen=200_000)
        self.texts: list[tuple[float, str]] = []  # the FCU's STATUSTEXTs (t, text)
        self.refused: list[tuple[float, str]] = []  # GCS commands the FCC refused
        self._commands: list[bytes] = []
        self._to_fcc: list = []  # the FCU's replies, for the FCC's next tick
        self.sim.add_task(self.TICK, self._tick, "arena")
        self.sim.add_task(lockstep.HEARTBEAT_TICKS * self.TICK, self._heartbeat,
                          "gcs-heartbeat")

    # ---- GCS side -------------------------------------------------------------------
    def command(self, cmd: cmds.Command) -> None:
        self._commands.append(cmds.encode(self.sim.t, cmd))

    def run(self, seconds: float) -> None:
        self.sim.run(seconds)

    def run_until(self, predicate, timeout: float) -> bool:
        return self.sim.run_until(lambda s: predicate(self), timeout)

    def _heartbeat(self, sim: Simulation, t: float) -> None:
        if self.gcs_alive:
            self.fcc.on_command(t, cmds.Heartbeat())

    # ---- wiring ---------------------------------------------------------------------
    def _tick(self, sim: Simulation, t: float) -> None:
        ep, fcu, fcc = self.endpoint, self.fcu, self.fcc
        down = self._to_fcc + [m for link, m in ep.periodic(t, 0.0) if link in (None, "api")]
        self._to_fcc = []
        for m in self._down.through(down):
            fcu.on_message(m, t)
            if m.get_type() == "STATUSTEXT":
                self.texts.append((t, str(m.text)))
        self.mocap.on_truth(self.body, through_truth(t, sim.truth))
        frames = [through_pose(f) for f in self.mocap.poll(t)]
        for raw in self._commands:
            try:
                fcc.on_command(t, cmds.decode(raw)[1])
            except cmds.CommandError as exc:  # as the fcc process: refused and logged
                self.refused.append((t, str(exc)))
        self._commands.clear()
        for f in frames:
            self.frames.append(f)
            fcc.on_mocap(t, f.capture_time, f.position, f.quaternion, f.tracking_valid)
        seen = fcu.digest()
        if seen is not None:
            fcc.on_fcu(t, seen)
        for action in fcc.step(t):
            fcu.execute(action, t)
        fcu.tick(t)
        for m in self._up.through(fcu.take()):
            self._to_fcc.extend(m2 for link, m2 in ep.handle(m, "api", t, 0.0)
                                if link in (None, "api"))
        if lockstep.io_tick(t) % lockstep.STATUS_TICKS == 0:
            self.statuses.append((t, msg.decode_json(msg.encode_json(t, fcc.status()))))

    # ---- views ----------------------------------------------------------------------
    def status(self) -> dict:
        """The FCC's newest status message ({} before the first)."""
        return self.statuses[-1][1] if self.statuses else {}

    @property
    def truth(self):
        return self.sim.truth

    def telemetry(self) -> dict:
        """The FCU telemetry fields fcu-sim publishes on ``learnfly/fcu/<veh>/telemetry``
        (one builder: :func:`fcu_sim.telemetry_digest.digest`)."""
        return digest(self.sim.autopilot)

    def refusals(self) -> dict[str, int]:
        """The FCU endpoint's refusal counters (``Set-point_refused``, ``Vision_refused``)."""
        return {k: n for k, n in self.endpoint.counters.items() if k.endswith("_refused")}

    def horizontal_error(self, target: np.ndarray) -> float:
        return float(np.linalg.norm(self.sim.truth.position[:2] - np.asarray(target)[:2]))

"""The whole arena in one process: fcu_sim's simulation, the GCS mocap emulator and the
FCC core wired together on sim time, without transports (docs/architecture.md, principle 1: one code
path, two ways to run it).

The wiring mirrors the three processes: world truth -> mocap emulator -> FCC core ->
(vision, set-points, commands) -> autopilot; GCS commands go straight to the FCC core.
:class:`InProcessExecutor` takes the FCC's typed actions as the MAVSDK shell does: each
set-point and pose becomes the MAVLink message MAVSDK would send for it
(:mod:`fcc.mavlink_encoding`) and passes the same validation fcu-sim's MAVLink endpoint
applies (:mod:`fcu_sim.mavlink.setpoints`); a refused one is counted with its reason and
never flown. Position set-points then take the vehicle's ``setpoint_link.delay``, as through
fcu-sim with ``--setpoint-delay vehicle``.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from fcc import actions as act
from fcc import mavlink_encoding as enc
from fcc.controllers import VehicleModel
from fcc.core import FccConfig, FccCore, FcuDigest, Geofence
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.harness import Simulation
from fcu_sim.mavlink import setpoints
from fcu_sim.telemetry_digest import digest
from fcu_sim.vehicle import load_vehicle
from gcs.arena import Arena, load_arena
from gcs.mocap import MocapEmulator, TruthSample
from learnfly import commands as cmds
from learnfly.px4 import LandedState, NavState


class InProcessExecutor:
    """FCC actions -> the simulation, through the FCU's MAVLink set-point validation.

    ``refused[what]`` counts the refusals ("Set-point", "Vision"), ``refusals`` keeps the
    latest ``(t, what, reason)``.
    """

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.want_offboard = False
        self.refused: Counter[str] = Counter()
        self.refusals: deque[tuple[float, str, str]] = deque(maxlen=256)

    def _refuse(self, what: str, reason: str) -> None:
        self.refused[what] += 1
        self.refusals.append((self.sim.t, what, reason))

    def _offboard(self, sp, reason: str) -> None:
        """What fcu-sim's endpoint does with a decoded set-point (``Endpoint._offboard``)."""
        sim = self.sim
        if isinstance(sp, TrajectorySetpoint) and sim.setpoint_delay > 0:
            sim.send(sp)  # the set-point link's delay; the commander checks on delivery
        elif sp is None or not sim.commander.offboard_setpoint(sim.t, sp):
            self._refuse("Set-point", reason or "invalid set-point")

    def execute(self, a: act.Action) -> None:
        """Carry out one FCC action."""
        sim = self.sim
        match a:
            case act.PositionSetpoint():
                m = enc.encode(a)
                sp, reason = setpoints.position_target(
                    m.coordinate_frame, m.type_mask, (m.x, m.y, m.z), (m.vx, m.vy, m.vz),
                    (m.afx, m.afy, m.afz), m.yaw, m.yaw_rate, sim.estimate.yaw)
                self._offboard(sp, reason)
            case act.AttitudeSetpoint():
                m = enc.encode(a)
                sp, reason = setpoints.attitude_target(
                    m.type_mask, m.q, (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate),
                    m.thrust, m.thrust_body)
                self._offboard(sp, reason)
            case act.VisionPose():
                m = enc.encode(a)
                sample, reason = setpoints.vision_fix(sim.t, (m.x, m.y, m.z),
                                                      euler=(m.roll, m.pitch, m.yaw))
                if sample is None:
                    self._refuse("Vision", reason)
                else:
                    sim.autopilot.on_position_fix(sample, "vision")
            case act.StartOffboard():
                self.want_offboard = True
            case act.Arm():
                sim.arm()
            case act.Disarm():
                sim.disarm()
            case act.Takeoff(altitude=alt):
                sim.takeoff(alt)
            case act.Land():
                self.want_offboard = False
                sim.land()
            case _:
                raise TypeError(f"not an FCC action: {a!r}")

    def tick(self) -> None:
        """Request OFFBOARD until the FCU is in it (as the MAVSDK shell retries)."""
        if self.want_offboard and self.sim.nav_state != NavState.OFFBOARD:
            self.want_offboard = not self.sim.set_mode(NavState.OFFBOARD)


class InProcessArena:
    """One vehicle in the arena, all cores in-process. ``command(cmd)`` talks to the FCC
    as the GCS does; ``run(seconds)`` advances sim time."""

    TICK = 0.004  # s: truth to the cameras and the FCC loop (250 Hz)

    def __init__(self, vehicle: str = "antx", arena: Arena | str = "flyart", seed: int = 0,
                 profile: str | None = None, fcc: FccConfig | None = None,
                 perturb: Mapping[str, Any] | None = None):
        """``perturb``: body scale factors for the simulated vehicle only
        (:meth:`fcu_sim.vehicle.Vehicle.perturbed`); the FCC keeps the nominal model."""
        self.arena = load_arena(arena) if isinstance(arena, str) else arena
        self.sim = Simulation(load_vehicle(vehicle, profile).perturbed(**(perturb or {})),
                              seed=seed)
        self.sim.vision_enabled = False  # the FCU sees the arena's mocap, through the FCC
        body = next((b for b, v in self.arena.bodies.items() if v == vehicle), vehicle)
        self.mocap = MocapEmulator(self.arena.mocap, [body], seed=seed + 1)
        self.fcc = FccCore(fcc or FccConfig(vehicle, body,
                                            model=VehicleModel.load(vehicle, profile),
                                            fence=Geofence(self.arena.north, self.arena.east,
                                                           self.arena.down)))
        self.body = body
        self.executor = InProcessExecutor(self.sim)
        self.gcs_alive = True  # the GCS heartbeats at 10 Hz while this is True
        self.frames: list = []  # the mocap frames the GCS saw (it runs the cameras)
        self.sim.add_task(self.TICK, self._tick, "arena")
        self.sim.add_task(0.1, self._heartbeat, "gcs-heartbeat")

    # ---- GCS side -------------------------------------------------------------------
    def command(self, cmd: cmds.Command) -> None:
        self.fcc.on_command(self.sim.t, cmd)

    def run(self, seconds: float) -> None:
        self.sim.run(seconds)

    def run_until(self, predicate, timeout: float) -> bool:
        return self.sim.run_until(lambda s: predicate(self), timeout)

    def _heartbeat(self, sim: Simulation, t: float) -> None:
        if self.gcs_alive:
            self.fcc.on_command(t, cmds.Heartbeat())

    # ---- wiring ---------------------------------------------------------------------
    def _tick(self, sim: Simulation, t: float) -> None:
        tr = sim.truth
        self.mocap.on_truth(self.body, TruthSample(t, tr.position, tr.quaternion))
        for frame in self.mocap.poll(t):
            self.frames.append(frame)
            self.fcc.on_mocap(t, frame.capture_time, frame.position, frame.quaternion,
                              frame.tracking_valid)
        est = sim.estimate
        self.fcc.on_fcu(t, FcuDigest(armed=sim.armed,
                                     in_air=sim.landed_state != LandedState.ON_GROUND,
                                     mode=sim.nav_state.name, position=est.position,
                                     velocity=est.velocity))
        for action in self.fcc.step(t):
            self.executor.execute(action)
        self.executor.tick()

    @property
    def truth(self):
        return self.sim.truth

    def telemetry(self) -> dict:
        """The FCU telemetry fields fcu-sim publishes on ``learnfly/fcu/<veh>/telemetry``
        (one builder: :func:`fcu_sim.telemetry_digest.digest`)."""
        return digest(self.sim.autopilot)

    def horizontal_error(self, target: np.ndarray) -> float:
        return float(np.linalg.norm(self.sim.truth.position[:2] - np.asarray(target)[:2]))

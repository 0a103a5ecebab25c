"""The whole arena in one process: fcu_sim's simulation, the GCS mocap emulator and the
FCC core wired together on sim time, without transports (docs/architecture.md, principle 1: one code
path, two ways to run it).

The wiring mirrors the three processes: world truth -> mocap emulator -> FCC core ->
(vision, set-points, commands) -> autopilot; GCS commands go straight to the FCC core.
The FCU's MAVLink set-point path is modelled by the vehicle's ``setpoint_link.delay``.
"""

from __future__ import annotations

import math

import numpy as np

from fcc.controllers import VehicleModel
from fcc.core import Action, FccConfig, FccCore, FcuDigest
from fcu_sim.commander import AttitudeSetpoint
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.harness import Simulation
from fcu_sim.physics.sensors import PositionSample
from gcs.arena import Arena, load_arena
from gcs.mocap import MocapEmulator, TruthSample
from learnfly import commands as cmds
from learnfly.geometry import quat_to_euler
from learnfly.px4 import LandedState, NavState


class InProcessArena:
    """One vehicle in the arena, all cores in-process. ``command(cmd)`` talks to the FCC
    as the GCS does; ``run(seconds)`` advances sim time."""

    TICK = 0.004  # s: truth to the cameras and the FCC loop (250 Hz)

    def __init__(self, vehicle: str = "antx", arena: Arena | str = "flyart", seed: int = 0,
                 profile: str | None = None, fcc: FccConfig | None = None):
        self.arena = load_arena(arena) if isinstance(arena, str) else arena
        self.sim = Simulation.create(vehicle, profile, seed=seed)
        self.sim.vision_enabled = False  # the FCU sees the arena's mocap, through the FCC
        body = next((b for b, v in self.arena.bodies.items() if v == vehicle), vehicle)
        self.mocap = MocapEmulator(self.arena.mocap, [body], seed=seed + 1)
        self.fcc = FccCore(fcc or FccConfig(vehicle, body,
                                            model=VehicleModel.load(vehicle, profile)))
        self.body = body
        self._want_offboard = False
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
                                     velocity=est.velocity, yaw=est.yaw, t=t))
        for action in self.fcc.step(t):
            self._execute(action)
        if self._want_offboard and sim.nav_state != NavState.OFFBOARD:
            self._want_offboard = not sim.set_mode(NavState.OFFBOARD)  # retried, as a shell

    def _execute(self, a: Action) -> None:
        sim = self.sim
        if a.kind == "vision":
            yaw = quat_to_euler(a.args["quaternion"])[2]
            sim.autopilot.on_position_fix(
                PositionSample(a.args["capture_time"], a.args["position"], yaw), "vision")
        elif a.kind == "setpoint":
            nan3 = np.full(3, math.nan)
            sim.send(TrajectorySetpoint(np.asarray(a.args["position"], dtype=float),
                                        np.asarray(a.args.get("velocity", nan3), dtype=float),
                                        np.asarray(a.args.get("acceleration", nan3), dtype=float),
                                        a.args.get("yaw", math.nan)))
        elif a.kind == "attitude":
            # attitude set-points come from the FCC on the drone, over the serial link:
            # the arena's transport delay of the position set-points does not apply
            sim.send(AttitudeSetpoint(np.asarray(a.args["q"], dtype=float),
                                      float(a.args["thrust"])), delayed=False)
        elif a.kind == "offboard":
            self._want_offboard = True
        elif a.kind == "arm":
            sim.arm()
        elif a.kind == "disarm":
            sim.disarm()
        elif a.kind == "takeoff":
            sim.takeoff(a.args["altitude"])
        elif a.kind == "land":
            self._want_offboard = False
            sim.land()
        elif a.kind == "hold":
            sim.hold()

    @property
    def truth(self):
        return self.sim.truth

    def horizontal_error(self, target: np.ndarray) -> float:
        return float(np.linalg.norm(self.sim.truth.position[:2] - np.asarray(target)[:2]))

"""The simulator's view of a vehicle: a :class:`learnfly.vehicle.VehicleDescription` turned
into physics, sensor and loop-rate parameters.

The vehicle files and their shared part (body, PX4 overrides, set-point link, identified
closed loops, profiles) are :mod:`learnfly.vehicle`'s; this module validates the
simulator-only sections (``sensors``, ``loops``) and builds :class:`RigidBodyParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fcu_sim.physics.quadrotor import RIG_NONE, RIG_PITCH_X, RigidBodyParams
from fcu_sim.physics.sensors import ImuParams, PositionSensorParams
from learnfly.config import ConfigError, Section
from learnfly.px4 import ParamStore
from learnfly.vehicle import (
    ClosedLoopTargets,
    SetpointLink,
    VehicleDescription,
    available_vehicles,
    load_description,
)

__all__ = ["LoopRates", "Vehicle", "available_vehicles", "load_vehicle", "rigid_body"]


@dataclass(frozen=True)
class LoopRates:
    physics_hz: float
    inner_hz: float  # IMU, attitude and rate loops
    outer_hz: float  # position filter and position loop


@dataclass(frozen=True)
class Vehicle:
    name: str
    profile: str
    description: str
    body: RigidBodyParams
    imu: ImuParams
    vision: PositionSensorParams
    gps: PositionSensorParams
    rates: LoopRates
    setpoint_link: SetpointLink
    px4: dict[str, float]
    targets: ClosedLoopTargets
    source: str

    def param_store(self) -> ParamStore:
        return ParamStore(self.px4, source=f"{self.source} px4")

    @property
    def hover_thrust(self) -> float:
        """Normalised collective that holds the weight (thrust linear in command)."""
        return self.body.mass * self.body.gravity / self.body.max_thrust

    def perturbed(self, mass: float = 1.0, inertia: float | tuple[float, float, float] = 1.0,
                  k_f: float = 1.0, c_drag: float = 1.0) -> Vehicle:
        """This vehicle with its body scaled: each argument multiplies the file's value
        (``inertia`` per principal axis or one factor for all). The PX4 parameters, the
        set-point link and the identified loops stay the nominal ones (``gcs sweep``)."""
        f = {"mass": mass, "k_f": k_f}
        scale = np.broadcast_to(np.asarray(inertia, dtype=float), (3,))
        for key, v in (*f.items(), *(("inertia", x) for x in scale)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Vehicle.perturbed: {key} factor = {v}, must be > 0")
        if not (math.isfinite(c_drag) and c_drag >= 0):  # no drag is a body too
            raise ValueError(f"Vehicle.perturbed: c_drag factor = {c_drag}, must be >= 0")
        b = self.body
        body = replace(b, mass=b.mass * mass, inertia=b.inertia * scale[:, None],
                       k_f=b.k_f * k_f, c_drag=b.c_drag * c_drag)
        return replace(self, body=body)


def rigid_body(d: VehicleDescription) -> RigidBodyParams:
    """Physics parameters of the described body (PX4 quad X rotor layout)."""
    b = d.body
    a = b.arm_length / math.sqrt(2.0)
    # PX4 quad X motor order: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW
    rotor_positions = np.array([[a, a, 0.0], [-a, -a, 0.0], [a, -a, 0.0], [-a, a, 0.0]])
    rotor_spin = np.array([1.0, 1.0, -1.0, -1.0])
    return RigidBodyParams(
        mass=b.mass, inertia=np.diag(b.inertia), k_f=b.k_f, k_m=b.k_m, tau_up=b.tau_up,
        tau_down=b.tau_down, omega_max=b.omega_max, rotor_positions=rotor_positions,
        rotor_spin=rotor_spin, c_drag=b.c_drag, k_rotor_drag=b.k_rotor_drag,
        gravity=b.gravity, rig=RIG_PITCH_X if b.rig == "pitch_x" else RIG_NONE,
    )


def start_state(north: float = 0.0, east: float = 0.0) -> np.ndarray:
    """The state vector of a vehicle at rest on the floor at ``(north, east)``, level."""
    from fcu_sim.physics.quadrotor import N_STATE

    x = np.zeros(N_STATE)
    x[0], x[1], x[6] = north, east, 1.0
    return x


def load_vehicle(name_or_path: str, profile: str | None = None) -> Vehicle:
    """Load a vehicle file (:func:`learnfly.vehicle.load_description`) for the simulator."""
    d = load_description(name_or_path, profile)
    se = Section(d.sim["sensors"], d.source, "sensors")
    imu_default = ImuParams()
    imu = ImuParams(**{
        k: se.number(k, v, min=0.0, max=10.0) for k, v in imu_default.__dict__.items()
    })
    vis = se.section("vision", {})
    vision = PositionSensorParams(
        rate_hz=vis.number("rate_hz", 100.0, min=1.0, max=1000.0),
        position_std=vis.number("position_std", 0.0005, min=0.0, max=1.0),
        yaw_std=vis.number("yaw_std", 0.002, min=0.0, max=1.0),
        latency=vis.number("latency", 0.005, min=0.0, max=1.0),
    )
    vis.finish()
    gp = se.section("gps", {})
    gps = PositionSensorParams(
        rate_hz=gp.number("rate_hz", 10.0, min=1.0, max=100.0),
        position_std=gp.number("position_std", 0.3, min=0.0, max=10.0),
        yaw_std=gp.number("yaw_std", 0.02, min=0.0, max=1.0),  # the magnetometer heading
        latency=gp.number("latency", 0.1, min=0.0, max=1.0),
    )
    gp.finish()
    se.finish()
    lo = Section(d.sim["loops"], d.source, "loops")
    rates = LoopRates(
        physics_hz=lo.number("physics_hz", 1000.0, min=100.0, max=10000.0),
        inner_hz=lo.number("inner_hz", 250.0, min=50.0, max=2000.0),
        outer_hz=lo.number("outer_hz", 100.0, min=10.0, max=500.0),
    )
    lo.finish()
    for key, hz in (("inner_hz", rates.inner_hz), ("outer_hz", rates.outer_hz)):
        ratio = rates.physics_hz / hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(d.source, f"loops.{key}", f"= {hz:g}, must divide physics_hz "
                                                          f"({rates.physics_hz:g})")
    return Vehicle(d.name, d.profile, d.description, rigid_body(d), imu, vision, gps, rates,
                   d.setpoint_link, d.px4, d.targets, d.source)

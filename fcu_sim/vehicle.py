"""Vehicle definitions: ``fcu_sim/vehicles/<name>.yaml``, validated at load.

A vehicle file has the physical parameters (with their derivation), the sensor noise, the
loop rates, the PX4 parameter set that tunes its cascade, the in-process model of the
set-point link, the closed-loop targets it is tuned to, and optional *profiles*: named
overrides of any of those (``antx`` has ``ch2``, the thesis Chapter 2 tuning).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fcu_sim.params import DECLARATIONS, ParamError, ParamStore
from fcu_sim.physics.quadrotor import RIG_NONE, RIG_PITCH_X, RigidBodyParams
from fcu_sim.physics.sensors import ImuParams, PositionSensorParams
from learnfly.config import ConfigError, Section, load_yaml

VEHICLE_DIR = Path(__file__).with_name("vehicles")


@dataclass(frozen=True)
class LoopRates:
    physics_hz: float
    inner_hz: float  # IMU, attitude and rate loops
    outer_hz: float  # position filter and position loop


@dataclass(frozen=True)
class SetpointLink:
    """In-process model of the path from the FCC to the FCU's position controller.

    ``delay`` is the transport + scheduling latency of the MAVLink set-point path that the
    harness models for in-process flights; a real MAVLink link replaces it (set 0 there).
    """

    delay: float
    rate_hz: float


@dataclass(frozen=True)
class ClosedLoopTargets:
    """What the cascade is tuned to reproduce (for the identification command)."""

    position_num: tuple[float, ...] | None
    position_den: tuple[float, ...] | None
    position_delay: float
    roll_bandwidth: float | None
    pitch_bandwidth: float | None
    source: str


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


def available_vehicles() -> list[str]:
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.yaml"))


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_vehicle(name_or_path: str, profile: str | None = None) -> Vehicle:
    """Load ``fcu_sim/vehicles/<name>.yaml`` (or a path), applying ``profile`` if given."""
    path = Path(name_or_path)
    if not path.suffix:
        path = VEHICLE_DIR / f"{name_or_path}.yaml"
        if not path.is_file():
            raise ConfigError(str(path), "", f"unknown vehicle {name_or_path!r} (available: "
                                             f"{', '.join(available_vehicles())})")
    data = load_yaml(path)
    source = str(path)
    base = data.pop("extends", None)
    if base is not None:
        base_path = VEHICLE_DIR / f"{base}.yaml"
        if not isinstance(base, str) or not base_path.is_file():
            raise ConfigError(source, "extends", f"= {base!r}, must name a vehicle file "
                                                 f"(available: {', '.join(available_vehicles())})")
        parent = load_yaml(base_path)
        parent.pop("profiles", None)
        parent.pop("default_profile", None)
        data = _merge(parent, data)
    profiles = data.pop("profiles", {}) or {}
    if not isinstance(profiles, dict):
        raise ConfigError(source, "profiles", "must be a mapping of profile name to overrides")
    default_profile = data.pop("default_profile", "base")
    profile = profile or default_profile
    if profile != "base":
        if profile not in profiles:
            raise ConfigError(source, "profiles", f"has no profile {profile!r} (available: "
                                                  f"base, {', '.join(profiles)})")
        over = dict(profiles[profile])
        over.pop("description", None)
        data = _merge(data, over)
    return _parse(Section(data, source), profile)


def _parse(s: Section, profile: str) -> Vehicle:
    name = s.text("name")
    description = s.text("description", "")
    s.text("notes", "")
    ph = s.section("physics")
    mass = ph.number("mass", min=0.01, max=50.0)
    inertia = ph.vector("inertia", 3)
    if min(inertia) <= 0:
        raise ph.error("inertia", f"= {list(inertia)}, each entry must be > 0 kg m²")
    arm = ph.number("arm_length", min=0.01, max=2.0)
    k_f = ph.number("k_f", min=0.0, min_exclusive=True)
    k_m = ph.number("k_m", min=0.0, max=0.2)
    tau_up = ph.number("tau_up", min=1e-3, max=1.0)
    tau_down = ph.number("tau_down", min=1e-3, max=1.0)
    omega_max = ph.number("omega_max", min=10.0, max=1e5)
    c_drag = ph.number("c_drag", 0.0, min=0.0, max=10.0)
    k_rd = ph.number("k_rotor_drag", 0.0, min=0.0, max=1.0)
    gravity = ph.number("gravity", 9.81, min=0.0, max=30.0)
    rig_name = ph.text("rig", "none", choices=("none", "pitch_x"))
    ph.finish()
    a = arm / math.sqrt(2.0)
    # PX4 quad X motor order: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW
    rotor_positions = np.array([[a, a, 0.0], [-a, -a, 0.0], [a, -a, 0.0], [-a, a, 0.0]])
    rotor_spin = np.array([1.0, 1.0, -1.0, -1.0])
    body = RigidBodyParams(
        mass=mass, inertia=np.diag(inertia), k_f=k_f, k_m=k_m, tau_up=tau_up, tau_down=tau_down,
        omega_max=omega_max, rotor_positions=rotor_positions, rotor_spin=rotor_spin,
        c_drag=c_drag, k_rotor_drag=k_rd, gravity=gravity,
        rig=RIG_PITCH_X if rig_name == "pitch_x" else RIG_NONE,
    )
    se = s.section("sensors", {})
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
    lo = s.section("loops", {})
    rates = LoopRates(
        physics_hz=lo.number("physics_hz", 1000.0, min=100.0, max=10000.0),
        inner_hz=lo.number("inner_hz", 250.0, min=50.0, max=2000.0),
        outer_hz=lo.number("outer_hz", 100.0, min=10.0, max=500.0),
    )
    lo.finish()
    for key, hz in (("inner_hz", rates.inner_hz), ("outer_hz", rates.outer_hz)):
        ratio = rates.physics_hz / hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(s.source, f"loops.{key}", f"= {hz:g}, must divide physics_hz "
                                                          f"({rates.physics_hz:g})")
    sl = s.section("setpoint_link", {})
    link = SetpointLink(delay=sl.number("delay", 0.0, min=0.0, max=2.0),
                        rate_hz=sl.number("rate_hz", 20.0, min=1.0, max=1000.0))
    sl.text("note", "")
    sl.finish()
    px4_raw = s.section("px4", {})
    px4 = {}
    for key in list(px4_raw.data):
        if key not in DECLARATIONS:
            raise px4_raw.error(key, "is not a PX4 parameter that fcu_sim implements")
        px4[key] = px4_raw.number(key)
    px4_raw.finish()
    try:
        ParamStore(px4, source=f"{s.source}: px4")
    except ParamError as exc:
        raise ConfigError(s.source, "px4", str(exc)) from exc
    tg = s.section("targets", {})
    pos = tg.section("position_loop", {})
    num = pos.raw("num", None)
    den = pos.raw("den", None)
    targets = ClosedLoopTargets(
        position_num=tuple(float(v) for v in num) if num else None,
        position_den=tuple(float(v) for v in den) if den else None,
        position_delay=pos.number("delay", 0.0, min=0.0, max=2.0),
        roll_bandwidth=tg.number("roll_bandwidth", None, min=0.0),
        pitch_bandwidth=tg.number("pitch_bandwidth", None, min=0.0),
        source=pos.text("source", ""),
    )
    pos.finish()
    tg.finish()
    s.finish()
    return Vehicle(name, profile, description, body, imu, vision, gps, rates, link, px4,
                   targets, s.source)

"""Vehicle descriptions: ``learnfly/vehicles/<name>.yaml``, validated at load.

A vehicle file describes one airframe to every process of the arena: the physical body
(with the derivation of its numbers), the PX4 parameter overrides that tune its cascade, the
model of the set-point link, the identified closed loops it is tuned to (thesis eqs. 9.12,
10.12, 10.13) and optional *profiles*: named overrides of any of those (``antx`` has ``ch2``,
the thesis Chapter 2 tuning). The simulator-only sections (``sensors``, ``loops``) are kept
as given and validated by ``fcu_sim.vehicle``, which also turns the body into physics
parameters; the FCC and the GCS read the rest without the simulator.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from learnfly.config import ConfigError, Section, load_yaml
from learnfly.px4 import DECLARATIONS, ParamError, ParamStore

VEHICLE_DIR = Path(__file__).with_name("vehicles")
SIM_SECTIONS = ("sensors", "loops")  # validated by fcu_sim.vehicle


@dataclass(frozen=True)
class Body:
    """The airframe as the vehicle file gives it (SI units, body FRD, quad X)."""

    mass: float  # kg
    inertia: tuple[float, float, float]  # kg m², principal axes
    arm_length: float  # m, centre to rotor
    k_f: float  # N/(rad/s)², rotor thrust coefficient
    k_m: float  # m, yaw torque per unit thrust
    tau_up: float  # s, motor time constant spinning up
    tau_down: float  # s, spinning down
    omega_max: float  # rad/s
    c_drag: float  # N/(m/s)², body drag
    k_rotor_drag: float  # rotor drag coefficient
    gravity: float  # m/s²
    rig: str  # "none" | "pitch_x" (the 2-DoF test rig)

    @property
    def max_thrust(self) -> float:
        """Total thrust at full rotor speed [N]."""
        return 4.0 * self.k_f * self.omega_max**2

    @property
    def hover_thrust(self) -> float:
        """Normalised collective that holds the weight (thrust linear in command)."""
        return self.mass * self.gravity / self.max_thrust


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
    """The identified closed loops the cascade is tuned to reproduce (x_sp -> x)."""

    position_num: tuple[float, ...] | None
    position_den: tuple[float, ...] | None
    position_delay: float
    roll_bandwidth: float | None
    pitch_bandwidth: float | None
    source: str


@dataclass(frozen=True)
class VehicleDescription:
    """One vehicle file with its profile applied."""

    name: str
    profile: str
    description: str
    body: Body
    setpoint_link: SetpointLink
    px4: dict[str, float]
    targets: ClosedLoopTargets
    sim: Mapping[str, Any]  # the simulator-only sections, as given
    source: str

    def param_store(self) -> ParamStore:
        """The vehicle's PX4 parameters: PX4 defaults with this file's overrides."""
        return ParamStore(self.px4, source=f"{self.source} px4")

    @property
    def hover_thrust(self) -> float:
        return self.body.hover_thrust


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


def load_description(name_or_path: str, profile: str | None = None) -> VehicleDescription:
    """Load ``learnfly/vehicles/<name>.yaml`` (or a path), applying ``profile`` if given."""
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


def _body(ph: Section) -> Body:
    inertia = ph.vector("inertia", 3)
    if min(inertia) <= 0:
        raise ph.error("inertia", f"= {list(inertia)}, each entry must be > 0 kg m²")
    body = Body(
        mass=ph.number("mass", min=0.01, max=50.0), inertia=inertia,  # type: ignore[arg-type]
        arm_length=ph.number("arm_length", min=0.01, max=2.0),
        k_f=ph.number("k_f", min=0.0, min_exclusive=True),
        k_m=ph.number("k_m", min=0.0, max=0.2),
        tau_up=ph.number("tau_up", min=1e-3, max=1.0),
        tau_down=ph.number("tau_down", min=1e-3, max=1.0),
        omega_max=ph.number("omega_max", min=10.0, max=1e5),
        c_drag=ph.number("c_drag", 0.0, min=0.0, max=10.0),
        k_rotor_drag=ph.number("k_rotor_drag", 0.0, min=0.0, max=1.0),
        gravity=ph.number("gravity", 9.81, min=0.0, max=30.0),
        rig=ph.text("rig", "none", choices=("none", "pitch_x")),
    )
    ph.finish()
    return body


def _parse(s: Section, profile: str) -> VehicleDescription:
    name = s.text("name")
    description = s.text("description", "")
    s.text("notes", "")
    body = _body(s.section("physics"))
    sim = {key: s.raw(key, {}) for key in SIM_SECTIONS}
    sl = s.section("setpoint_link", {})
    link = SetpointLink(delay=sl.number("delay", 0.0, min=0.0, max=2.0),
                        rate_hz=sl.number("rate_hz", 20.0, min=1.0, max=1000.0))
    sl.text("note", "")
    sl.finish()
    px4_raw = s.section("px4", {})
    px4 = {}
    for key in list(px4_raw.data):
        if key not in DECLARATIONS:
            raise px4_raw.error(key, "is not a PX4 parameter that learnfly implements")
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
    return VehicleDescription(name, profile, description, body, link, px4, targets, sim,
                              s.source)

"""Arena configuration (``gcs/arenas/<name>.yaml``): flight volume, geodetic origin, the
motion-capture camera model and the rigid bodies it tracks. Validated at load."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from learnfly.config import ConfigError, Section, load_yaml

ARENA_DIR = Path(__file__).with_name("arenas")


@dataclass(frozen=True)
class Occlusion:
    body: str
    start: float  # s of sim time
    duration: float  # s


@dataclass(frozen=True)
class MocapConfig:
    rate_hz: float
    latency: float
    position_std: float
    attitude_std: float
    dropout_probability: float
    occlusions: tuple[Occlusion, ...] = ()


@dataclass(frozen=True)
class Arena:
    name: str
    north: tuple[float, float]
    east: tuple[float, float]
    down: tuple[float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    mocap: MocapConfig
    bodies: dict[str, str] = field(default_factory=dict)
    source: str = ""

    def contains(self, ned, margin: float = 0.0) -> bool:
        """Is the NED point inside the flight volume shrunk by ``margin``?"""
        n, e, d = ned
        return (self.north[0] + margin <= n <= self.north[1] - margin
                and self.east[0] + margin <= e <= self.east[1] - margin
                and self.down[0] + margin <= d <= self.down[1])


def _interval(s: Section, key: str) -> tuple[float, float]:
    lo, hi = s.vector(key, 2)
    if not lo < hi:
        raise s.error(key, f"= [{lo:g}, {hi:g}], must be [low, high] with low < high")
    return lo, hi


def available_arenas() -> list[str]:
    """The arena names of ``gcs/arenas/*.yaml``."""
    return sorted(f.stem for f in ARENA_DIR.glob("*.yaml"))


def load_arena(name_or_path: str = "flyart") -> Arena:
    path = Path(name_or_path)
    if not path.suffix:
        path = ARENA_DIR / f"{name_or_path}.yaml"
    s = Section(load_yaml(path), str(path))
    name = s.text("name")
    s.text("description", "")
    vol = s.section("flight_volume")
    north, east, down = _interval(vol, "north"), _interval(vol, "east"), _interval(vol, "down")
    vol.finish()
    geo = s.section("geodetic_origin")
    lat = geo.number("lat_deg", min=-90.0, max=90.0)
    lon = geo.number("lon_deg", min=-180.0, max=180.0)
    alt = geo.number("alt_m", min=-500.0, max=9000.0)
    geo.finish()
    mc = s.section("mocap")
    occlusions = []
    raw = mc.raw("occlusions", [])
    if not isinstance(raw, list):
        raise mc.error("occlusions", "must be a list of {body, start, duration}")
    for i, item in enumerate(raw):
        o = Section(item, s.source, f"mocap.occlusions[{i}]")
        occlusions.append(Occlusion(o.text("body"), o.number("start", min=0.0),
                                    o.number("duration", min=0.0, min_exclusive=True)))
        o.finish()
    mocap = MocapConfig(
        rate_hz=mc.number("rate_hz", min=30.0, max=240.0),
        latency=mc.number("latency", min=0.0, max=0.1),
        position_std=mc.number("position_std", min=0.0, max=0.01),
        attitude_std=mc.number("attitude_std", min=0.0, max=0.1),
        dropout_probability=mc.number("dropout_probability", 0.0, min=0.0, max=1.0),
        occlusions=tuple(occlusions),
    )
    mc.finish()
    bodies_raw = s.raw("bodies")
    if not isinstance(bodies_raw, dict) or not bodies_raw:
        raise s.error("bodies", "must map rigid-body names to vehicle names")
    bodies = {str(k): str(v) for k, v in bodies_raw.items()}
    s.finish()
    for o in occlusions:
        if o.body not in bodies:
            raise ConfigError(s.source, "mocap.occlusions", f"names body {o.body!r}, not one of "
                                                            f"{', '.join(bodies)}")
    return Arena(name, north, east, down, lat, lon, alt, mocap, bodies, s.source)

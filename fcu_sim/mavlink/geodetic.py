"""Local NED <-> geodetic around the arena's origin (pure).

A local tangent plane with the WGS-84 radii of curvature at the origin latitude; over an
arena of a few metres the error is far below a millimetre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class GeodeticOrigin:
    lat_deg: float = 45.50  # default: an indoor arena near Milan (Politecnico, FlyART)
    lon_deg: float = 9.23
    alt_m: float = 130.0  # AMSL of the arena floor

    def __post_init__(self):
        if not (-90 < self.lat_deg < 90 and -180 <= self.lon_deg <= 180
                and -500 < self.alt_m < 9000):
            raise ValueError(f"geodetic origin {self.lat_deg}, {self.lon_deg}, {self.alt_m} "
                             "out of range (lat in (-90, 90), lon in [-180, 180], alt in "
                             "(-500, 9000) m)")

    def _radii(self) -> tuple[float, float]:
        s = math.sin(math.radians(self.lat_deg))
        d = 1.0 - WGS84_E2 * s * s
        r_n = WGS84_A * (1 - WGS84_E2) / d**1.5  # meridian radius
        r_e = WGS84_A / math.sqrt(d)  # prime vertical radius
        return r_n, r_e

    def to_geodetic(self, ned) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m AMSL) of a local NED point."""
        r_n, r_e = self._radii()
        lat = self.lat_deg + math.degrees(float(ned[0]) / r_n)
        lon = self.lon_deg + math.degrees(float(ned[1]) / (r_e * math.cos(
            math.radians(self.lat_deg))))
        return lat, lon, self.alt_m - float(ned[2])

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        r_n, r_e = self._radii()
        north = math.radians(lat_deg - self.lat_deg) * r_n
        east = math.radians(lon_deg - self.lon_deg) * r_e * math.cos(math.radians(self.lat_deg))
        return north, east, self.alt_m - alt_m

"""Geodetic <-> local NED about the home origin (flat-earth tangent plane, WGS-84 radii).

Within a few kilometres of home the tangent-plane error is below a centimetre, and the
conversion is a few multiplications, so it is cheap enough for every telemetry message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

WGS84_A_M: Final = 6378137.0
WGS84_E2: Final = 6.69437999014e-3


@dataclass(frozen=True, slots=True)
class GeoOrigin:
    """Home: the NED origin on the ground, altitude AMSL in metres."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def _radii_m(self) -> tuple[float, float]:
        lat = math.radians(self.lat_deg)
        s = math.sin(lat)
        d = 1.0 - WGS84_E2 * s * s
        r_n = WGS84_A_M / math.sqrt(d)  # prime vertical
        r_m = WGS84_A_M * (1.0 - WGS84_E2) / (d * math.sqrt(d))  # meridian
        return r_m, r_n * math.cos(lat)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        r_m, r_e = self._radii_m
        n = math.radians(lat_deg - self.lat_deg) * r_m
        e = math.radians(lon_deg - self.lon_deg) * r_e
        return n, e, self.alt_m - alt_m

    def to_geodetic(self, n_m: float, e_m: float, d_m: float) -> tuple[float, float, float]:
        r_m, r_e = self._radii_m
        return (
            self.lat_deg + math.degrees(n_m / r_m),
            self.lon_deg + math.degrees(e_m / r_e),
            self.alt_m - d_m,
        )


PX4_SITL_HOME = GeoOrigin(47.397742, 8.545594, 488.0)
"""PX4 SITL's default home, so scripts written for PX4 SITL fly unmodified."""


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi

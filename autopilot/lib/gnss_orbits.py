"""Satellite positions from an almanac: near-circular Keplerian orbits on a shared clock.

Pure maths shared by the simulator (its constellation moves the satellites the receiver
sees) and the flight stack (its almanac, handed over at start like a real receiver's,
predicts the sky for the planner's HDOP cost). Two-body orbits, no perturbations.

Time: constellation time = ``start_epoch_s`` + sim time. At constellation time 0 the
inertial frame and the Earth-fixed (ECEF) frame coincide; the Earth then turns at the WGS-84
rate. Satellite positions are computed with numpy for all satellites at once (~30 us).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from autopilot.lib.geodesy import WGS84_A_M, WGS84_E2

MU_EARTH_M3_S2: Final = 3.986005e14
"""WGS-84 gravitational parameter as used by GPS (IS-GPS-200)."""
OMEGA_EARTH_RAD_S: Final = 7.2921151467e-5
"""WGS-84 Earth rotation rate."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class OrbitElements:
    """Keplerian elements of one satellite at constellation time 0."""

    prn: int
    semi_major_axis_m: float
    eccentricity: float
    inclination_rad: float
    raan_rad: float
    """Right ascension of the ascending node (inertial, at time 0)."""
    arg_perigee_rad: float
    mean_anomaly_rad: float

    @property
    def period_s(self) -> float:
        """T = 2 pi sqrt(a^3 / mu)."""
        return 2.0 * math.pi * math.sqrt(self.semi_major_axis_m**3 / MU_EARTH_M3_S2)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    """WGS-84 geodetic (height above the ellipsoid) to ECEF metres."""
    lat = math.radians(lat_deg)
    lon = math.radians(lon_deg)
    s = math.sin(lat)
    r_n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s * s)
    c = (r_n + alt_m) * math.cos(lat)
    return c * math.cos(lon), c * math.sin(lon), (r_n * (1.0 - WGS84_E2) + alt_m) * s


class Constellation:
    """Satellites on Keplerian orbits; all queries take the sim time in seconds."""

    __slots__ = ("_a", "_b", "_e", "_m0", "_mm", "_p", "_q", "elements", "prns", "start_epoch_s")

    def __init__(self, elements: tuple[OrbitElements, ...], start_epoch_s: float = 0.0) -> None:
        if not elements:
            raise ValueError("Constellation: needs at least one satellite")
        self.elements = elements
        self.start_epoch_s = start_epoch_s
        self.prns = tuple(el.prn for el in elements)
        self._a = np.array([el.semi_major_axis_m for el in elements])
        self._e = np.array([el.eccentricity for el in elements])
        self._b = self._a * np.sqrt(1.0 - self._e**2)
        self._m0 = np.array([el.mean_anomaly_rad for el in elements])
        self._mm = np.sqrt(MU_EARTH_M3_S2 / self._a**3)
        # perigee (P) and semi-latus (Q) unit vectors in the inertial frame: the orbit is
        # r = a (cos E - e) P + b sin E Q, so propagation needs no per-call rotations
        p_rows, q_rows = [], []
        for el in elements:
            co, so = math.cos(el.raan_rad), math.sin(el.raan_rad)
            cw, sw = math.cos(el.arg_perigee_rad), math.sin(el.arg_perigee_rad)
            ci, si = math.cos(el.inclination_rad), math.sin(el.inclination_rad)
            p_rows.append((co * cw - so * sw * ci, so * cw + co * sw * ci, sw * si))
            q_rows.append((-co * sw - so * cw * ci, -so * sw + co * cw * ci, cw * si))
        self._p = np.array(p_rows)
        self._q = np.array(q_rows)

    def positions_ecef(self, t_s: float) -> np.ndarray:
        """(N, 3) ECEF positions in metres at sim time ``t_s``.

        Kepler's equation by its second-order series E = M + e sin M (1 + e cos M): for
        e <= 0.011 the error is below e^3 / 2 ~ 1e-6 rad (~30 m along a 26,560 km orbit,
        2e-6 rad in direction from the ground), far below what the sky view can notice."""
        tc = self.start_epoch_s + t_s
        m = self._m0 + self._mm * tc
        e = self._e
        ecc = m + e * np.sin(m) * (1.0 + e * np.cos(m))
        x = self._a * (np.cos(ecc) - e)
        y = self._b * np.sin(ecc)
        inertial = x[:, None] * self._p + y[:, None] * self._q
        th = OMEGA_EARTH_RAD_S * tc  # Earth's rotation angle since the reference epoch
        c, s = math.cos(th), math.sin(th)
        rot = np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))  # rows: ECEF <- ECI^T
        return inertial @ rot

    def az_el(
        self, lat_deg: float, lon_deg: float, alt_m: float, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Azimuth (clockwise from north, [0, 2 pi)) and elevation (rad) of every satellite
        seen from a geodetic position, in the order of :attr:`prns`."""
        return az_el_from(self.positions_ecef(t_s), lat_deg, lon_deg, alt_m)

    def visible_satellites(
        self, lat_deg: float, lon_deg: float, alt_m: float, t_s: float, mask_deg: float
    ) -> list[tuple[int, float, float]]:
        """(prn, az_rad, el_rad) of the satellites above the elevation mask."""
        az, el = self.az_el(lat_deg, lon_deg, alt_m, t_s)
        mask = math.radians(mask_deg)
        return [
            (p, a, e)
            for p, a, e in zip(self.prns, az.tolist(), el.tolist(), strict=True)
            if e > mask
        ]


def az_el_from(
    sat_ecef: np.ndarray, lat_deg: float, lon_deg: float, alt_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth and elevation of ECEF points from a geodetic position (ENU rotation)."""
    rx, ry, rz = geodetic_to_ecef(lat_deg, lon_deg, alt_m)
    lat = math.radians(lat_deg)
    lon = math.radians(lon_deg)
    sp, cp = math.sin(lat), math.cos(lat)
    sl, cl = math.sin(lon), math.cos(lon)
    dx = sat_ecef[:, 0] - rx
    dy = sat_ecef[:, 1] - ry
    dz = sat_ecef[:, 2] - rz
    east = -sl * dx + cl * dy
    north = -sp * cl * dx - sp * sl * dy + cp * dz
    up = cp * cl * dx + cp * sl * dy + sp * dz
    az = np.arctan2(east, north) % (2.0 * math.pi)
    el = np.arctan2(up, np.hypot(east, north))
    return az, el


@dataclass(frozen=True, slots=True)
class Almanac:
    """What a receiver knows of the constellation before it flies: every satellite's
    orbit, the epoch of sim time 0, and the elevation mask below which it ignores one."""

    elements: tuple[OrbitElements, ...]
    start_epoch_s: float = 0.0
    mask_deg: float = 10.0

    def constellation(self) -> Constellation:
        return Constellation(self.elements, self.start_epoch_s)

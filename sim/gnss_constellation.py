"""A deterministic GPS-like satellite constellation on the sim clock.

Near-circular Keplerian orbits (two-body, no perturbations), six planes at 55 degrees as in
the GPS baseline (IS-GPS-200 / the SPS performance standard: 6 planes A-F, 60 degrees apart
in right ascension, a = 26,560 km). The orbit elements are generated, not taken from an
almanac, so a run is reproducible without data files; the sky they give from mid-latitudes
(8-12 satellites above 10 degrees) is that of the real constellation.

Time: constellation time = ``start_epoch_s`` + sim time. At constellation time 0 the
inertial frame and the Earth-fixed (ECEF) frame coincide; the Earth then turns at the WGS-84
rate. Satellite positions are computed with numpy for all satellites at once (~30 us).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.lib.geodesy import WGS84_A_M, WGS84_E2

MU_EARTH_M3_S2 = 3.986005e14
"""WGS-84 gravitational parameter as used by GPS (IS-GPS-200)."""
OMEGA_EARTH_RAD_S = 7.2921151467e-5
"""WGS-84 Earth rotation rate."""
GPS_SEMI_MAJOR_AXIS_M = 26_560_000.0
GPS_INCLINATION_RAD = math.radians(55.0)
GALILEO_SEMI_MAJOR_AXIS_M = 29_600_000.0
GALILEO_INCLINATION_RAD = math.radians(56.0)
GALILEO_PRN_OFFSET = 200
"""Galileo satellites are numbered 201.. (GPS keeps 1..32), still fitting a uint8."""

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


def walker_elements(
    plane_sizes: tuple[int, ...],
    semi_major_axis_m: float,
    inclination_rad: float,
    first_prn: int = 1,
    raan0_rad: float = 0.0,
    phase_step_rad: float = 0.0,
) -> tuple[OrbitElements, ...]:
    """Satellites evenly spaced in each of len(plane_sizes) planes whose nodes are evenly
    spaced in right ascension; plane k is phased by k x phase_step. Small deterministic
    eccentricities (0.002..0.011) and perigees make the orbits near-circular, not circular."""
    planes = len(plane_sizes)
    out: list[OrbitElements] = []
    prn = first_prn
    for k, size in enumerate(plane_sizes):
        raan = raan0_rad + 2.0 * math.pi * k / planes
        for j in range(size):
            i = prn - first_prn
            ecc = 0.002 + 0.001 * ((7 * i) % 10)
            w = math.radians((37.0 * i) % 360.0)
            m = 2.0 * math.pi * j / size + k * phase_step_rad
            out.append(
                OrbitElements(
                    prn=prn,
                    semi_major_axis_m=semi_major_axis_m,
                    eccentricity=ecc,
                    inclination_rad=inclination_rad,
                    raan_rad=raan % (2.0 * math.pi),
                    arg_perigee_rad=w,
                    mean_anomaly_rad=(m - w) % (2.0 * math.pi),
                )
            )
            prn += 1
    return tuple(out)


GPS_PLANE_SIZES = (6, 5, 5, 5, 5, 5)
"""31 satellites: 6 planes A-F, the baseline 4 slots each plus expanded/spare slots."""


def gps_constellation(start_epoch_s: float = 0.0) -> Constellation:
    """31 GPS-like satellites, PRN 1..31."""
    return Constellation(
        walker_elements(
            GPS_PLANE_SIZES,
            GPS_SEMI_MAJOR_AXIS_M,
            GPS_INCLINATION_RAD,
            first_prn=1,
            raan0_rad=math.radians(17.0),
            phase_step_rad=math.radians(9.0),
        ),
        start_epoch_s,
    )


def galileo_constellation(start_epoch_s: float = 0.0) -> Constellation:
    """Galileo-like Walker 24/3/1 at 56 degrees, a = 29,600 km, PRN 201..224."""
    return Constellation(
        walker_elements(
            (8, 8, 8),
            GALILEO_SEMI_MAJOR_AXIS_M,
            GALILEO_INCLINATION_RAD,
            first_prn=GALILEO_PRN_OFFSET + 1,
            phase_step_rad=2.0 * math.pi / 24.0,
        ),
        start_epoch_s,
    )


def combined(*constellations: Constellation) -> Constellation:
    """One constellation of all the satellites of several (e.g. GPS + Galileo); the start
    epoch is the first one's."""
    elements = tuple(el for c in constellations for el in c.elements)
    if len({el.prn for el in elements}) != len(elements):
        raise ValueError("combined: PRNs must be unique")
    return Constellation(elements, constellations[0].start_epoch_s)

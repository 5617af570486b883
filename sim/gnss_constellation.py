"""Deterministic GNSS constellations on the sim clock: GPS, Galileo, GLONASS, BeiDou.

Near-circular Keplerian orbits (two-body, no perturbations) in each system's real planes:

* GPS: 31 satellites in 6 planes at 55 degrees, 60 degrees apart in right ascension,
  a = 26,560 km (20,200 km up; IS-GPS-200 / the SPS performance standard, planes A-F);
* Galileo: Walker 24/3/1 at 56 degrees, a = 29,600 km (23,222 km up);
* GLONASS: Walker 24/3/1 at 64.8 degrees, a = 25,478 km (19,100 km up);
* BeiDou-3 MEO: Walker 24/3/1 at 55 degrees, a = 27,906 km (21,528 km up). BeiDou's GEO
  and IGSO satellites are not modelled (from Europe they are low in the south-east).

The orbit elements are generated, not taken from an almanac, so a run is reproducible
without data files; the sky they give from mid-latitudes (GPS 8-12 satellites above 10
degrees, all four ~28-34) is that of the real constellations.

Time: constellation time = ``start_epoch_s`` + sim time. At constellation time 0 the
inertial frame and the Earth-fixed (ECEF) frame coincide; the Earth then turns at the WGS-84
rate. Satellite positions are computed with numpy for all satellites at once (~30 us).

The orbit maths (:class:`Constellation`, :class:`OrbitElements`) is pure and lives in
:mod:`autopilot.lib.gnss_orbits`, shared with the flight stack's almanac; this module
generates the simulated constellations from it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from autopilot.lib.gnss_orbits import (
    MU_EARTH_M3_S2,
    OMEGA_EARTH_RAD_S,
    Constellation,
    OrbitElements,
    az_el_from,
    geodetic_to_ecef,
)
from sim.world import GNSS_SYSTEMS

__all__ = [
    "BEIDOU_PRN_OFFSET",
    "GALILEO_PRN_OFFSET",
    "GLONASS_PRN_OFFSET",
    "GNSS_SYSTEMS",
    "GPS_PLANE_SIZES",
    "MU_EARTH_M3_S2",
    "OMEGA_EARTH_RAD_S",
    "Constellation",
    "OrbitElements",
    "az_el_from",
    "beidou_constellation",
    "combined",
    "constellation_for",
    "galileo_constellation",
    "geodetic_to_ecef",
    "glonass_constellation",
    "gps_constellation",
    "multi_constellation",
    "walker_elements",
]

GPS_SEMI_MAJOR_AXIS_M = 26_560_000.0
GPS_INCLINATION_RAD = math.radians(55.0)
GALILEO_SEMI_MAJOR_AXIS_M = 29_600_000.0
GALILEO_INCLINATION_RAD = math.radians(56.0)
GALILEO_PRN_OFFSET = 200
"""Galileo satellites are numbered 201.. (GPS keeps 1..32), still fitting a uint8."""
GLONASS_SEMI_MAJOR_AXIS_M = 25_478_000.0
GLONASS_INCLINATION_RAD = math.radians(64.8)
GLONASS_PRN_OFFSET = 64
"""GLONASS satellites are 65..88, the NMEA / u-blox numbering (slot + 64)."""
BEIDOU_SEMI_MAJOR_AXIS_M = 27_906_000.0
BEIDOU_INCLINATION_RAD = math.radians(55.0)
BEIDOU_PRN_OFFSET = 158
"""BeiDou satellites are 159..182, u-blox's BeiDou block (159 + PRN - 1)."""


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


def glonass_constellation(start_epoch_s: float = 0.0) -> Constellation:
    """GLONASS-like Walker 24/3/1 at 64.8 degrees, a = 25,478 km, PRN 65..88 (planes
    120 degrees apart, slots 45 degrees apart, adjacent planes phased by 15 degrees)."""
    return Constellation(
        walker_elements(
            (8, 8, 8),
            GLONASS_SEMI_MAJOR_AXIS_M,
            GLONASS_INCLINATION_RAD,
            first_prn=GLONASS_PRN_OFFSET + 1,
            raan0_rad=math.radians(41.0),
            phase_step_rad=2.0 * math.pi / 24.0,
        ),
        start_epoch_s,
    )


def beidou_constellation(start_epoch_s: float = 0.0) -> Constellation:
    """BeiDou-3 MEO-like Walker 24/3/1 at 55 degrees, a = 27,906 km, PRN 159..182."""
    return Constellation(
        walker_elements(
            (8, 8, 8),
            BEIDOU_SEMI_MAJOR_AXIS_M,
            BEIDOU_INCLINATION_RAD,
            first_prn=BEIDOU_PRN_OFFSET + 1,
            raan0_rad=math.radians(79.0),
            phase_step_rad=2.0 * math.pi / 24.0,
        ),
        start_epoch_s,
    )


_BUILDERS: dict[str, Callable[[float], Constellation]] = {
    "gps": gps_constellation,
    "galileo": galileo_constellation,
    "glonass": glonass_constellation,
    "beidou": beidou_constellation,
}
assert tuple(_BUILDERS) == GNSS_SYSTEMS


def constellation_for(systems: Sequence[str], start_epoch_s: float = 0.0) -> Constellation:
    """The satellites of the named systems (a scenario's ``[gnss] constellations``)."""
    if not systems:
        raise ValueError("constellation_for: name at least one system")
    unknown = [s for s in systems if s not in _BUILDERS]
    if unknown:
        raise ValueError(f"constellation_for: unknown {unknown}, not in {GNSS_SYSTEMS}")
    return combined(*(_BUILDERS[s](start_epoch_s) for s in systems))


def multi_constellation(start_epoch_s: float = 0.0) -> Constellation:
    """The default receiver's sky: GPS + Galileo + GLONASS + BeiDou MEO (103 satellites)."""
    return constellation_for(GNSS_SYSTEMS, start_epoch_s)


def combined(*constellations: Constellation) -> Constellation:
    """One constellation of all the satellites of several (e.g. GPS + Galileo); the start
    epoch is the first one's."""
    elements = tuple(el for c in constellations for el in c.elements)
    if len({el.prn for el in elements}) != len(elements):
        raise ValueError("combined: PRNs must be unique")
    return Constellation(elements, constellations[0].start_epoch_s)

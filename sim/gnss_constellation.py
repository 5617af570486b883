"""A deterministic GPS-like satellite constellation on the sim clock.

Near-circular Keplerian orbits (two-body, no perturbations), six planes at 55 degrees as in
the GPS baseline (IS-GPS-200 / the SPS performance standard: 6 planes A-F, 60 degrees apart
in right ascension, a = 26,560 km). The orbit elements are generated, not taken from an
almanac, so a run is reproducible without data files; the sky they give from mid-latitudes
(8-12 satellites above 10 degrees) is that of the real constellation.

Time: constellation time = ``start_epoch_s`` + sim time. At constellation time 0 the
inertial frame and the Earth-fixed (ECEF) frame coincide; the Earth then turns at the WGS-84
rate. Satellite positions are computed with numpy for all satellites at once (~30 us).

The orbit maths (:class:`Constellation`, :class:`OrbitElements`) is pure and lives in
:mod:`autopilot.lib.gnss_orbits`, shared with the flight stack's almanac; this module
generates the simulated constellations from it.
"""

from __future__ import annotations

import math

from autopilot.lib.gnss_orbits import (
    MU_EARTH_M3_S2,
    OMEGA_EARTH_RAD_S,
    Constellation,
    OrbitElements,
    az_el_from,
    geodetic_to_ecef,
)

__all__ = [
    "GALILEO_PRN_OFFSET",
    "GPS_PLANE_SIZES",
    "MU_EARTH_M3_S2",
    "OMEGA_EARTH_RAD_S",
    "Constellation",
    "OrbitElements",
    "az_el_from",
    "combined",
    "galileo_constellation",
    "geodetic_to_ecef",
    "gps_constellation",
    "walker_elements",
]

GPS_SEMI_MAJOR_AXIS_M = 26_560_000.0
GPS_INCLINATION_RAD = math.radians(55.0)
GALILEO_SEMI_MAJOR_AXIS_M = 29_600_000.0
GALILEO_INCLINATION_RAD = math.radians(56.0)
GALILEO_PRN_OFFSET = 200
"""Galileo satellites are numbered 201.. (GPS keeps 1..32), still fitting a uint8."""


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

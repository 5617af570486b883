"""Sensor messages: what the sensors hand the flight stack (PX4's sensor_* uORB topics).

The simulator's sensor models (``sim.sensors``, ``sim.gnss_receiver``) publish these; the
estimator consumes them. They carry measurements only, never the true state.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

Vec3 = tuple[float, float, float]

GPS_FIX_TYPE_NO_FIX: Final = 0
GPS_FIX_TYPE_3D_FIX: Final = 3


@dataclass(init=False, slots=True, unsafe_hash=True)
class ImuSample:
    time_us: Final[int]
    accel_body_m_s2: Final[Vec3]
    """Specific force (at rest, level: (0, 0, -g))."""
    gyro_rad_s: Final[Vec3]

    def __init__(self, time_us: int, accel_body_m_s2: Vec3, gyro_rad_s: Vec3) -> None:
        self.time_us = time_us
        self.accel_body_m_s2 = accel_body_m_s2
        self.gyro_rad_s = gyro_rad_s


@dataclass(init=False, slots=True, unsafe_hash=True)
class BaroSample:
    time_us: Final[int]
    pressure_pa: Final[float]
    temperature_c: Final[float]
    alt_amsl_m: Final[float]
    """Barometric (ISA) altitude computed from the measured pressure."""

    def __init__(
        self,
        time_us: int,
        pressure_pa: float,
        temperature_c: float,
        alt_amsl_m: float,
    ) -> None:
        self.time_us = time_us
        self.pressure_pa = pressure_pa
        self.temperature_c = temperature_c
        self.alt_amsl_m = alt_amsl_m


@dataclass(init=False, slots=True, unsafe_hash=True)
class MagSample:
    time_us: Final[int]
    field_body_gauss: Final[Vec3]

    def __init__(self, time_us: int, field_body_gauss: Vec3) -> None:
        self.time_us = time_us
        self.field_body_gauss = field_body_gauss


@dataclass(init=False, slots=True, unsafe_hash=True)
class GnssFix:
    time_us: Final[int]
    """Time of the measurement; the fix is delivered ``gnss_latency_s`` later."""
    lat_deg: Final[float]
    lon_deg: Final[float]
    alt_amsl_m: Final[float]
    vel_ned_m_s: Final[Vec3]
    fix_type: Final[int]
    """MAVLink GPS_FIX_TYPE: 0 no fix, 3 3D fix."""
    satellites: Final[int]
    eph_m: Final[float]
    epv_m: Final[float]
    hdop: Final[float]
    vdop: Final[float]
    cog_rad: Final[float]
    """Course over ground in [0, 2 pi), from the measured velocity."""

    def __init__(
        self,
        time_us: int,
        lat_deg: float,
        lon_deg: float,
        alt_amsl_m: float,
        vel_ned_m_s: Vec3,
        fix_type: int,
        satellites: int,
        eph_m: float,
        epv_m: float,
        hdop: float,
        vdop: float,
        cog_rad: float,
    ) -> None:
        self.time_us = time_us
        self.lat_deg = lat_deg
        self.lon_deg = lon_deg
        self.alt_amsl_m = alt_amsl_m
        self.vel_ned_m_s = vel_ned_m_s
        self.fix_type = fix_type
        self.satellites = satellites
        self.eph_m = eph_m
        self.epv_m = epv_m
        self.hdop = hdop
        self.vdop = vdop
        self.cog_rad = cog_rad

"""Sensor messages: what the sensors hand the flight stack (PX4's sensor_* uORB topics).

The simulator's sensor models (``sim.sensors``, ``sim.gnss_receiver``) publish these; the
estimator consumes them. They carry measurements only, never the true state.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]

GPS_FIX_TYPE_NO_FIX = 0
GPS_FIX_TYPE_3D_FIX = 3


@dataclass(frozen=True, slots=True)
class ImuSample:
    time_us: int
    accel_body_m_s2: Vec3
    """Specific force (at rest, level: (0, 0, -g))."""
    gyro_rad_s: Vec3


@dataclass(frozen=True, slots=True)
class BaroSample:
    time_us: int
    pressure_pa: float
    temperature_c: float
    alt_amsl_m: float
    """Barometric (ISA) altitude computed from the measured pressure."""


@dataclass(frozen=True, slots=True)
class MagSample:
    time_us: int
    field_body_gauss: Vec3


@dataclass(frozen=True, slots=True)
class GnssFix:
    time_us: int
    """Time of the measurement; the fix is delivered ``gnss_latency_s`` later."""
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: Vec3
    fix_type: int
    """MAVLink GPS_FIX_TYPE: 0 no fix, 3 3D fix."""
    satellites: int
    eph_m: float
    epv_m: float
    hdop: float
    vdop: float
    cog_rad: float
    """Course over ground in [0, 2 pi), from the measured velocity."""

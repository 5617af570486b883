"""What the flight stack believes about the vehicle: the estimator's output.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(init=False, slots=True, unsafe_hash=True)
class AttitudeRates:
    """The part of an estimate the inner (attitude + rate) loop reads, built every fast tick
    (a full :class:`Estimate` is built at the outer-loop rate only)."""

    quat_wxyz: Final[Quat]
    """Attitude, body -> earth (w, x, y, z)."""
    rates_body_rad_s: Final[Vec3]

    def __init__(self, quat_wxyz: Quat, rates_body_rad_s: Vec3) -> None:
        self.quat_wxyz = quat_wxyz
        self.rates_body_rad_s = rates_body_rad_s


@dataclass(init=False, slots=True, unsafe_hash=True)
class Estimate:
    """The vehicle state as estimated; controllers and telemetry read only this.

    NED position about home (m), NED velocity (m/s), attitude quaternion body->earth
    (w, x, y, z) and its ZYX Euler angles (rad), body rates (rad/s), specific force in the
    body frame (m/s^2), and validity flags the health report and arming checks use.
    """

    time_us: Final[int]
    pos_ned_m: Final[Vec3]
    vel_ned_m_s: Final[Vec3]
    quat_wxyz: Final[Quat]
    roll_rad: Final[float]
    pitch_rad: Final[float]
    yaw_rad: Final[float]
    rates_body_rad_s: Final[Vec3]
    accel_body_m_s2: Final[Vec3]
    attitude_valid: Final[bool]
    local_position_valid: Final[bool]
    global_position_valid: Final[bool]
    gyro_healthy: Final[bool]
    accel_healthy: Final[bool]
    mag_healthy: Final[bool]
    baro_healthy: Final[bool]
    gps_healthy: Final[bool]
    eph_m: Final[float]
    epv_m: Final[float]

    def __init__(
        self,
        time_us: int,
        pos_ned_m: Vec3,
        vel_ned_m_s: Vec3,
        quat_wxyz: Quat,
        roll_rad: float,
        pitch_rad: float,
        yaw_rad: float,
        rates_body_rad_s: Vec3,
        accel_body_m_s2: Vec3,
        attitude_valid: bool = True,
        local_position_valid: bool = True,
        global_position_valid: bool = True,
        gyro_healthy: bool = True,
        accel_healthy: bool = True,
        mag_healthy: bool = True,
        baro_healthy: bool = True,
        gps_healthy: bool = True,
        eph_m: float = 0.5,
        epv_m: float = 0.8,
    ) -> None:
        self.time_us = time_us
        self.pos_ned_m = pos_ned_m
        self.vel_ned_m_s = vel_ned_m_s
        self.quat_wxyz = quat_wxyz
        self.roll_rad = roll_rad
        self.pitch_rad = pitch_rad
        self.yaw_rad = yaw_rad
        self.rates_body_rad_s = rates_body_rad_s
        self.accel_body_m_s2 = accel_body_m_s2
        self.attitude_valid = attitude_valid
        self.local_position_valid = local_position_valid
        self.global_position_valid = global_position_valid
        self.gyro_healthy = gyro_healthy
        self.accel_healthy = accel_healthy
        self.mag_healthy = mag_healthy
        self.baro_healthy = baro_healthy
        self.gps_healthy = gps_healthy
        self.eph_m = eph_m
        self.epv_m = epv_m

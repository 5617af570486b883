"""What the flight stack believes about the vehicle: the estimator's output."""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class AttitudeRates:
    """The part of an estimate the inner (attitude + rate) loop reads, built every fast tick
    (a full :class:`Estimate` is built at the outer-loop rate only)."""

    quat_wxyz: Quat
    """Attitude, body -> earth (w, x, y, z)."""
    rates_body_rad_s: Vec3


@dataclass(frozen=True, slots=True)
class Estimate:
    """The vehicle state as estimated; controllers and telemetry read only this.

    NED position about home (m), NED velocity (m/s), attitude quaternion body->earth
    (w, x, y, z) and its ZYX Euler angles (rad), body rates (rad/s), specific force in the
    body frame (m/s^2), and validity flags the health report and arming checks use.
    """

    time_us: int
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    quat_wxyz: Quat
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rates_body_rad_s: Vec3
    accel_body_m_s2: Vec3
    attitude_valid: bool = True
    local_position_valid: bool = True
    global_position_valid: bool = True
    gyro_healthy: bool = True
    accel_healthy: bool = True
    mag_healthy: bool = True
    baro_healthy: bool = True
    gps_healthy: bool = True
    eph_m: float = 0.5
    epv_m: float = 0.8

"""SYS_STATUS sensor bits from the stack's own checks, never from the simulator.

A sensor is healthy while its samples reach the stack (freshness of the newest sample
the stack received) and the EKF accepts them (the estimate's health flags: fused within
its innovation gates recently); the GNSS bit needs a fresh 3D fix, the EKF's GNSS health
and a valid global position; the motor outputs are unhealthy once the motor-failure
detector has declared a motor failed; AHRS and the control bits follow the estimate's
validity; PREARM_CHECK is the commander's arming check.
"""

from __future__ import annotations

from typing import Final

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.view import TelemetryView

SENSOR_GYRO = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
SENSOR_ACCEL = mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
SENSOR_MAG = mav.MAV_SYS_STATUS_SENSOR_3D_MAG
SENSOR_BARO = mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
SENSOR_GPS = mav.MAV_SYS_STATUS_SENSOR_GPS
SENSOR_ANGULAR_RATE = mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
SENSOR_ATTITUDE = mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
SENSOR_YAW = mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
SENSOR_Z = mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
SENSOR_XY = mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
SENSOR_MOTORS = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
SENSOR_AHRS = mav.MAV_SYS_STATUS_AHRS
SENSOR_BATTERY = mav.MAV_SYS_STATUS_SENSOR_BATTERY
SENSOR_PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK

PRESENT = (
    SENSOR_GYRO
    | SENSOR_ACCEL
    | SENSOR_MAG
    | SENSOR_BARO
    | SENSOR_GPS
    | SENSOR_ANGULAR_RATE
    | SENSOR_ATTITUDE
    | SENSOR_YAW
    | SENSOR_Z
    | SENSOR_XY
    | SENSOR_MOTORS
    | SENSOR_AHRS
    | SENSOR_BATTERY
    | SENSOR_PREARM
)
"""Everything this vehicle has; all of it is enabled."""

IMU_TIMEOUT_US: Final = 100_000
"""The IMU delivers every 4 ms: 25 missed samples is a dead IMU."""
AUX_TIMEOUT_US: Final = 500_000
"""Baro and mag deliver at 50 Hz (the EKF's own timeout, ekf._SENSOR_TIMEOUT_S)."""
GNSS_TIMEOUT_US: Final = 1_500_000
"""The receiver reports at 5-10 Hz, with or without a fix: silence means it is gone."""


def gnss_has_3d_fix(view: TelemetryView) -> bool:
    """The newest fix the stack received is 3D and younger than GNSS_TIMEOUT_US."""
    fix = view.gnss
    return fix is not None and fix.fix_type >= 3 and view.now_us - fix.time_us < GNSS_TIMEOUT_US


def sensor_bits(view: TelemetryView) -> tuple[int, int, int]:
    """(present, enabled, healthy) SYS_STATUS bitmasks."""
    est = view.estimate()
    now = view.now_us
    healthy = 0
    imu_fresh = now - view.imu.time_us <= IMU_TIMEOUT_US
    if imu_fresh and est.gyro_healthy:
        healthy |= SENSOR_GYRO | SENSOR_ANGULAR_RATE
    if imu_fresh and est.accel_healthy:
        healthy |= SENSOR_ACCEL
    if now - view.mag.time_us <= AUX_TIMEOUT_US and est.mag_healthy:
        healthy |= SENSOR_MAG
    baro_ok = now - view.baro.time_us <= AUX_TIMEOUT_US and est.baro_healthy
    if baro_ok:
        healthy |= SENSOR_BARO
    if gnss_has_3d_fix(view) and est.gps_healthy and est.global_position_valid:
        healthy |= SENSOR_GPS
    if est.attitude_valid:
        healthy |= SENSOR_AHRS | SENSOR_ATTITUDE | SENSOR_YAW
    if est.local_position_valid:
        healthy |= SENSOR_XY
    if est.local_position_valid or baro_ok:
        healthy |= SENSOR_Z
    if view.controller.failed_motor_mask == 0:
        healthy |= SENSOR_MOTORS
    if view.battery.remaining_frac() > view.param("BAT_CRIT_THR"):
        healthy |= SENSOR_BATTERY
    c = view.commander
    if c.armed or c.arming_refusal(est, now) is None:
        healthy |= SENSOR_PREARM
    return PRESENT, PRESENT, healthy

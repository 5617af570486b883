"""What the sensors told the stack: HIGHRES_IMU, SCALED_PRESSURE, GPS_RAW_INT,
GPS_STATUS and VIBRATION, each from the sensor messages the stack received.

GPS_RAW_INT and GPS_STATUS carry the receiver's newest fix (``GnssFix``) and nothing
else. The fix holds how many satellites it used, not which: GPS_STATUS reports that count
as satellites_visible and leaves the per-satellite arrays (PRN, used, elevation, azimuth,
SNR) zero, which MAVLink reads as "no per-satellite information" (PX4 does the same when
its receiver driver gives no satellite info)."""

from __future__ import annotations

import math
from typing import Final

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.codec import args_packer
from autopilot.mavlink.telemetry.view import TelemetryView

HIGHRES_ALL_FIELDS: Final = 0x1FFF
"""HIGHRES_IMU fields_updated: accel, gyro, mag, abs/diff pressure, pressure alt, temp."""
GEOID_SEPARATION_M: Final = 48.0
"""alt_ellipsoid - alt_amsl: one constant, about the geoid height at PX4's default home (Zurich)."""
COG_MIN_SPEED_M_S: Final = 0.3
"""Below this the course over ground is noise: reported unknown (65535)."""
_UNKNOWN_U16: Final = 65535
_GPS_STATUS_NONE = [0] * 20
_GPS = mav.MAVLink_gps_raw_int_message
_GPS_PACK = args_packer(_GPS)


def _cdeg(rad: float) -> int:
    return round(math.degrees(rad) * 100.0)


class SensorTelemetry:
    """Builders of the sensor messages over one view."""

    __slots__ = ("v",)

    def __init__(self, view: TelemetryView) -> None:
        self.v = view

    def highres_imu(self, sim_us: int) -> mav.MAVLink_message:
        v = self.v
        imu, mag, baro = v.imu, v.mag, v.baro
        return mav.MAVLink_highres_imu_message(
            imu.time_us,
            *imu.accel_body_m_s2,
            *imu.gyro_rad_s,
            *mag.field_body_gauss,
            baro.pressure_pa / 100.0,
            0.0,
            baro.alt_amsl_m,
            baro.temperature_c,
            HIGHRES_ALL_FIELDS,
            0,
        )

    def scaled_pressure(self, sim_us: int) -> mav.MAVLink_message:
        baro = self.v.baro
        return mav.MAVLink_scaled_pressure_message(
            sim_us // 1000 & 0xFFFFFFFF,
            baro.pressure_pa / 100.0,
            0.0,
            round(baro.temperature_c * 100),
            0,
        )

    def _args_gps_raw_int(self, sim_us: int) -> tuple[int, ...]:
        fix = self.v.gnss
        u16 = _UNKNOWN_U16
        if fix is None:  # no fix message yet
            return (
                sim_us, mav.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, u16, u16, u16, u16, 0, 0, 0, 0, 0, 0, 0
            )  # fmt: skip
        vn, ve, _ = fix.vel_ned_m_s
        speed = math.hypot(vn, ve)
        return (
            fix.time_us,
            # the receiver is there: without a fix MAVLink says NO_FIX (1); 0 is NO_GPS
            max(fix.fix_type, mav.GPS_FIX_TYPE_NO_FIX),
            round(fix.lat_deg * 1e7),
            round(fix.lon_deg * 1e7),
            round(fix.alt_amsl_m * 1000),
            min(65534, round(fix.hdop * 100)),
            min(65534, round(fix.vdop * 100)),
            round(speed * 100),
            _cdeg(fix.cog_rad) % 36000 if speed > COG_MIN_SPEED_M_S else u16,
            fix.satellites,
            round((fix.alt_amsl_m + GEOID_SEPARATION_M) * 1000),
            round(fix.eph_m * 1000),
            round(fix.epv_m * 1000),
            200,
            0,
            0,
        )

    def gps_raw_int(self, sim_us: int) -> mav.MAVLink_message:
        return _GPS(*self._args_gps_raw_int(sim_us))

    def payload_gps_raw_int(self, sim_us: int) -> bytes:
        return _GPS_PACK(self._args_gps_raw_int(sim_us))

    def gps_status(self, sim_us: int) -> mav.MAVLink_message:
        """The satellites the newest fix used (count only: see the module docstring)."""
        fix = self.v.gnss
        n = 0 if fix is None else max(0, min(255, fix.satellites))
        z = _GPS_STATUS_NONE
        return mav.MAVLink_gps_status_message(n, z, z, z, z, z)

    def vibration(self, sim_us: int) -> mav.MAVLink_message:
        """Vibration RMS per axis and the accelerometer's clipping count (one IMU: the
        second and third counters are 0)."""
        vib = self.v.vibration
        vx, vy, vz = vib.vibration_m_s2
        return mav.MAVLink_vibration_message(sim_us, vx, vy, vz, vib.clipping & 0xFFFFFFFF, 0, 0)

"""Telemetry content: builds each MAVLink message from the vehicle's current state.

The endpoints decide *when* a message is due (per-link rates, REQUEST_MESSAGE); this
module decides *what* it says. Position, attitude and health come from the estimate, as a
real autopilot reports them; GPS_RAW_INT carries what the receiver really has; battery and
servo outputs come from the power and actuator state. Health bits are set only while the
sensor or estimate they stand for really is healthy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from autopilot import __version__

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle

S = mav  # short alias for the enum constants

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

CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)


def _sw_version() -> int:
    """PX4-style flight_sw_version: major<<24 | minor<<16 | patch<<8 | FIRMWARE_VERSION_TYPE."""
    parts = [int(p) for p in __version__.split(".")[:3]]
    major, minor, patch = [*parts, 0, 0, 0][:3]
    return (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_DEV


PayloadFn = Callable[[int], bytes]

_ATT = mav.MAVLink_attitude_message
_ATTQ = mav.MAVLink_attitude_quaternion_message
_GPI = mav.MAVLink_global_position_int_message
_LPN = mav.MAVLink_local_position_ned_message
_ALT = mav.MAVLink_altitude_message
_ESS = mav.MAVLink_extended_sys_state_message
_ATT_PACK = _ATT.unpacker.pack
_ATTQ_PACK = _ATTQ.unpacker.pack
_GPI_PACK = _GPI.unpacker.pack
_LPN_PACK = _LPN.unpacker.pack
_ALT_PACK = _ALT.unpacker.pack
_ESS_PACK = _ESS.unpacker.pack


def _cdeg(rad: float) -> int:
    return round(math.degrees(rad) * 100.0)


class VehicleTelemetry:
    """The vehicle's ``TelemetrySource``: ``build(msg_id, sim_us)`` returns a fresh message."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.v = vehicle
        self._builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            mav.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
            mav.MAVLINK_MSG_ID_GPS_STATUS: self.gps_status,
            mav.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.servo_output_raw,
            mav.MAVLINK_MSG_ID_MISSION_CURRENT: self.mission_current,
            mav.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
            mav.MAVLINK_MSG_ID_ATTITUDE_TARGET: self.attitude_target,
            mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self.position_target_local_ned,
            mav.MAVLINK_MSG_ID_HIGHRES_IMU: self.highres_imu,
            mav.MAVLINK_MSG_ID_SCALED_PRESSURE: self.scaled_pressure,
            mav.MAVLINK_MSG_ID_ALTITUDE: self.altitude,
            mav.MAVLINK_MSG_ID_BATTERY_STATUS: self.battery_status,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
            mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS: self.estimator_status,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            mav.MAVLINK_MSG_ID_ODOMETRY: self.odometry,
            mav.MAVLINK_MSG_ID_WIND_COV: self.wind_cov,
            mav.MAVLINK_MSG_ID_VIBRATION: self.vibration,
        }

    def supported(self) -> frozenset[int]:
        return frozenset(self._builders)

    def payload_builders(self) -> dict[int, tuple[PayloadFn, bytes]]:
        """The fast path of the hot streams (90 of the ~115 default frames per second):
        msg id -> (payload(sim_us), crc_extra byte), the payload of ``build(msg_id)``
        packed straight from the same field values without a message object. Each pair
        shares one ``_args_*`` method with its builder, so their content cannot differ
        (tests/protocol/test_codec_fast.py compares the frames)."""
        return {
            _ATT.id: (self._payload_attitude, bytes((_ATT.crc_extra,))),
            _ATTQ.id: (self._payload_attitude_quaternion, bytes((_ATTQ.crc_extra,))),
            _GPI.id: (self._payload_global_position_int, bytes((_GPI.crc_extra,))),
            _LPN.id: (self._payload_local_position_ned, bytes((_LPN.crc_extra,))),
            _ALT.id: (self._payload_altitude, bytes((_ALT.crc_extra,))),
            _ESS.id: (self._payload_extended_sys_state, bytes((_ESS.crc_extra,))),
        }

    def build(self, msg_id: int, sim_us: int) -> mav.MAVLink_message | None:
        builder = self._builders.get(msg_id)
        return builder(sim_us) if builder is not None else None

    # ------------------------------------------------------------- identity
    def heartbeat(self, sim_us: int) -> mav.MAVLink_message:
        c = self.v.commander
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_HEXAROTOR,
            mav.MAV_AUTOPILOT_PX4,
            c.base_mode,
            c.custom_mode,
            c.system_status,
            3,
        )

    def autopilot_version(self, sim_us: int) -> mav.MAVLink_message:
        uid = 0x4845_5853_0000_0000 | self.v.config.sysid  # "HEXS" + sysid: unique per instance
        return mav.MAVLink_autopilot_version_message(
            CAPABILITIES,
            _sw_version(),
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0x1209,
            0x4858,
            uid,
            [0] * 18,
        )

    def system_time(self, sim_us: int) -> mav.MAVLink_message:
        return mav.MAVLink_system_time_message(0, sim_us // 1000 & 0xFFFFFFFF)

    # --------------------------------------------------------------- health
    def sensor_bits(self) -> tuple[int, int, int]:
        """(present, enabled, healthy) SYS_STATUS bitmasks from real sensor/estimate state."""
        est = self.v.estimate
        c = self.v.commander
        present = (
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
        enabled = present
        healthy = SENSOR_ANGULAR_RATE | SENSOR_ATTITUDE | SENSOR_YAW | SENSOR_Z | SENSOR_MOTORS
        if est.gyro_healthy:
            healthy |= SENSOR_GYRO
        if est.accel_healthy:
            healthy |= SENSOR_ACCEL
        if est.mag_healthy:
            healthy |= SENSOR_MAG
        if est.baro_healthy:
            healthy |= SENSOR_BARO
        if self.receiver_has_3d_fix() and est.global_position_valid:
            healthy |= SENSOR_GPS
        if est.local_position_valid:
            healthy |= SENSOR_XY
        if est.attitude_valid:
            healthy |= SENSOR_AHRS
        if self.battery_remaining_frac() > self.v.params.get("BAT_CRIT_THR"):
            healthy |= SENSOR_BATTERY
        if c.armed or c.arming_refusal(est, self.v.now_us) is None:
            healthy |= SENSOR_PREARM
        return present, enabled, healthy

    def receiver_has_3d_fix(self) -> bool:
        """The receiver's newest fix is 3D and younger than 1.5 s (it reports at 5-10 Hz,
        with or without a fix: silence means the receiver is gone)."""
        fix = self.v.gnss
        return fix is not None and fix.fix_type >= 3 and self.v.now_us - fix.time_us < 1_500_000

    def battery_remaining_frac(self) -> float:
        """The battery estimator's state of charge (0..1; NaN before its first sample)."""
        return self.v.battery_estimator.remaining_frac

    def _battery_percent(self) -> int:
        """remaining in %, -1 when unknown (MAVLink's convention)."""
        r = self.battery_remaining_frac()
        return round(r * 100) if math.isfinite(r) else -1

    def sys_status(self, sim_us: int) -> mav.MAVLink_message:
        present, enabled, healthy = self.sensor_bits()
        be = self.v.battery_estimator
        return mav.MAVLink_sys_status_message(
            present,
            enabled,
            healthy,
            200,
            round(be.voltage_filtered_v * 1000),
            round(be.current_filtered_a * 100),
            self._battery_percent(),
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def battery_status(self, sim_us: int) -> mav.MAVLink_message:
        be = self.v.battery_estimator
        cells = self.v.params.get_int("BAT1_N_CELLS")
        cell_mv = round(be.voltage_filtered_v / cells * 1000)
        shown = min(cells, 10)  # the message has ten cells
        voltages = [cell_mv] * shown + [65535] * (10 - shown)
        remaining = self.battery_remaining_frac()
        consumed_mah = round(be.discharged_mah)
        return mav.MAVLink_battery_status_message(
            0,
            mav.MAV_BATTERY_FUNCTION_ALL,
            mav.MAV_BATTERY_TYPE_LIPO,
            2500,
            voltages[:10],
            round(be.current_filtered_a * 100),
            consumed_mah,
            -1,
            self._battery_percent(),
            0,
            mav.MAV_BATTERY_CHARGE_STATE_OK
            if remaining > self.v.params.get("BAT_LOW_THR")
            else mav.MAV_BATTERY_CHARGE_STATE_LOW,
            [0, 0, 0, 0],
            0,
            0,
        )

    # ------------------------------------------------------------- position
    def _global(self) -> tuple[float, float, float]:
        n, e, d = self.v.estimate.pos_ned_m
        return self.v.config.home.to_geodetic(n, e, d)

    def _args_global_position_int(self, sim_us: int) -> tuple[int, ...]:
        est = self.v.estimate
        lat, lon, alt = self._global()
        rel = -(est.pos_ned_m[2] - self.v.commander.home_ned_m[2])
        vn, ve, vd = est.vel_ned_m_s
        hdg = math.degrees(est.yaw_rad) % 360.0
        return (
            sim_us // 1000 & 0xFFFFFFFF,
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000),
            round(rel * 1000),
            round(vn * 100),
            round(ve * 100),
            round(vd * 100),
            round(hdg * 100) % 36000,
        )

    def global_position_int(self, sim_us: int) -> mav.MAVLink_message:
        return _GPI(*self._args_global_position_int(sim_us))

    def _payload_global_position_int(self, sim_us: int) -> bytes:
        return _GPI_PACK(*self._args_global_position_int(sim_us))

    def _args_local_position_ned(self, sim_us: int) -> tuple[float, ...]:
        est = self.v.estimate
        return (sim_us // 1000 & 0xFFFFFFFF, *est.pos_ned_m, *est.vel_ned_m_s)

    def local_position_ned(self, sim_us: int) -> mav.MAVLink_message:
        return _LPN(*self._args_local_position_ned(sim_us))

    def _payload_local_position_ned(self, sim_us: int) -> bytes:
        return _LPN_PACK(*self._args_local_position_ned(sim_us))

    def odometry(self, sim_us: int) -> mav.MAVLink_message:
        """The estimate; with the EKF its variances fill the covariance diagonals
        (pose: position, then the attitude error about north, east, down; velocity: NED
        velocity variances, as the EKF holds them), the rest is 0 (not NaN: known)."""
        est = self.v.estimate
        var = self.v.estimator.variances()
        if var is None:  # truth mode: no covariance (NaN in the first element)
            pose = [math.nan] * 21
            twist = [math.nan] * 21
            kind = mav.MAV_ESTIMATOR_TYPE_NAIVE
        else:
            pose = [0.0] * 21
            twist = [0.0] * 21
            for k, i in zip((0, 6, 11, 15, 18, 20), range(6), strict=True):
                pose[k] = var[i] if i < 3 else var[6 + i - 3]
            for k, i in zip((0, 6, 11), range(3), strict=True):
                twist[k] = var[3 + i]
            twist[15] = twist[18] = twist[20] = math.nan  # no angular-rate covariance
            kind = mav.MAV_ESTIMATOR_TYPE_AUTOPILOT
        return mav.MAVLink_odometry_message(
            sim_us,
            mav.MAV_FRAME_LOCAL_NED,
            mav.MAV_FRAME_BODY_FRD,
            *est.pos_ned_m,
            list(est.quat_wxyz),
            *self._vel_body(),
            *est.rates_body_rad_s,
            pose,
            twist,
            0,
            kind,
            100 if est.local_position_valid else 0,
        )

    def _vel_body(self) -> tuple[float, float, float]:
        est = self.v.estimate
        w, x, y, z = est.quat_wxyz
        vn, ve, vd = est.vel_ned_m_s
        # v_body = R^T v_earth with R the body->earth rotation of q
        r00 = 1 - 2 * (y * y + z * z)
        r01 = 2 * (x * y - w * z)
        r02 = 2 * (x * z + w * y)
        r10 = 2 * (x * y + w * z)
        r11 = 1 - 2 * (x * x + z * z)
        r12 = 2 * (y * z - w * x)
        r20 = 2 * (x * z - w * y)
        r21 = 2 * (y * z + w * x)
        r22 = 1 - 2 * (x * x + y * y)
        return (
            r00 * vn + r10 * ve + r20 * vd,
            r01 * vn + r11 * ve + r21 * vd,
            r02 * vn + r12 * ve + r22 * vd,
        )

    def gps_raw_int(self, sim_us: int) -> mav.MAVLink_message | None:
        fix = self.v.gnss
        if fix is None:
            return mav.MAVLink_gps_raw_int_message(
                sim_us,
                mav.GPS_FIX_TYPE_NO_FIX,
                0,
                0,
                0,
                65535,
                65535,
                65535,
                65535,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        vn, ve, _ = fix.vel_ned_m_s
        speed = math.hypot(vn, ve)
        return mav.MAVLink_gps_raw_int_message(
            fix.time_us,
            # the receiver is there: without a fix MAVLink says NO_FIX (1); 0 is NO_GPS
            max(fix.fix_type, mav.GPS_FIX_TYPE_NO_FIX),
            round(fix.lat_deg * 1e7),
            round(fix.lon_deg * 1e7),
            round(fix.alt_amsl_m * 1000),
            min(65534, round(fix.hdop * 100)),
            min(65534, round(fix.vdop * 100)),
            round(speed * 100),
            _cdeg(fix.cog_rad) % 36000 if speed > 0.3 else 65535,
            fix.satellites,
            round((fix.alt_amsl_m + 48.0) * 1000),
            round(fix.eph_m * 1000),
            round(fix.epv_m * 1000),
            200,
            0,
            0,
        )

    def gps_status(self, sim_us: int) -> mav.MAVLink_message:
        """The satellites the receiver tracked at its last measurement (up to 20)."""
        sats = self.v.gnss_receiver.tracked[:20]
        pad = [0] * (20 - len(sats))
        return mav.MAVLink_gps_status_message(
            len(sats),
            [s.prn for s in sats] + pad,
            [1] * len(sats) + pad,
            [max(0, min(90, round(math.degrees(s.el_rad)))) for s in sats] + pad,
            [round(math.degrees(s.az_rad) % 360.0 * 255.0 / 360.0) for s in sats] + pad,
            [max(0, min(255, round(s.snr_db_hz))) for s in sats] + pad,
        )

    def home_position(self, sim_us: int) -> mav.MAVLink_message | None:
        c = self.v.commander
        if not c.home_valid:
            return None
        hn, he, hd = c.home_ned_m
        return mav.MAVLink_home_position_message(
            round(c.home_lat_deg * 1e7),
            round(c.home_lon_deg * 1e7),
            round(c.home_alt_m * 1000),
            hn,
            he,
            hd,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            sim_us,
        )

    def _args_altitude(self, sim_us: int) -> tuple[float, ...]:
        est = self.v.estimate
        amsl = self.v.config.home.alt_m - est.pos_ned_m[2]
        rel = -(est.pos_ned_m[2] - self.v.commander.home_ned_m[2])
        return (sim_us, amsl, amsl, -est.pos_ned_m[2], rel, math.nan, -est.pos_ned_m[2])

    def altitude(self, sim_us: int) -> mav.MAVLink_message:
        return _ALT(*self._args_altitude(sim_us))

    def _payload_altitude(self, sim_us: int) -> bytes:
        return _ALT_PACK(*self._args_altitude(sim_us))

    def vfr_hud(self, sim_us: int) -> mav.MAVLink_message:
        est = self.v.estimate
        vn, ve, vd = est.vel_ned_m_s
        gs = math.hypot(vn, ve)
        hdg = round(math.degrees(est.yaw_rad)) % 360
        thr = round(100 * max(0.0, min(1.0, self.v.cascade.thrust_target)))
        amsl = self.v.config.home.alt_m - est.pos_ned_m[2]
        return mav.MAVLink_vfr_hud_message(gs, gs, hdg, thr, amsl, -vd)

    # ------------------------------------------------------------- attitude
    def _args_attitude(self, sim_us: int) -> tuple[float, ...]:
        est = self.v.estimate
        return (
            sim_us // 1000 & 0xFFFFFFFF,
            est.roll_rad,
            est.pitch_rad,
            est.yaw_rad,
            *est.rates_body_rad_s,
        )

    def attitude(self, sim_us: int) -> mav.MAVLink_message:
        return _ATT(*self._args_attitude(sim_us))

    def _payload_attitude(self, sim_us: int) -> bytes:
        return _ATT_PACK(*self._args_attitude(sim_us))

    def _args_attitude_quaternion(self, sim_us: int) -> tuple[float, ...]:
        """The fields before repr_offset_q (always (0, 0, 0, 0): no offset)."""
        est = self.v.estimate
        return (sim_us // 1000 & 0xFFFFFFFF, *est.quat_wxyz, *est.rates_body_rad_s)

    def attitude_quaternion(self, sim_us: int) -> mav.MAVLink_message:
        return _ATTQ(*self._args_attitude_quaternion(sim_us), [0.0] * 4)

    def _payload_attitude_quaternion(self, sim_us: int) -> bytes:
        return _ATTQ_PACK(*self._args_attitude_quaternion(sim_us), 0.0, 0.0, 0.0, 0.0)

    def attitude_target(self, sim_us: int) -> mav.MAVLink_message:
        cas = self.v.cascade
        return mav.MAVLink_attitude_target_message(
            sim_us // 1000 & 0xFFFFFFFF,
            0,
            list(cas.attitude_target_quat),
            *cas.rates_target,
            cas.thrust_target,
        )

    def position_target_local_ned(self, sim_us: int) -> mav.MAVLink_message:
        sp = self.v.setpoint
        return mav.MAVLink_position_target_local_ned_message(
            sim_us // 1000 & 0xFFFFFFFF,
            mav.MAV_FRAME_LOCAL_NED,
            0,
            *sp.pos_ned_m,
            *sp.vel_ned_m_s,
            *sp.acc_ned_m_s2,
            sp.yaw_rad,
            sp.yaw_rate_rad_s,
        )

    # -------------------------------------------------------------- sensors
    def highres_imu(self, sim_us: int) -> mav.MAVLink_message:
        imu = self.v.imu
        mag = self.v.mag.field_body_gauss
        baro = self.v.baro
        return mav.MAVLink_highres_imu_message(
            imu.time_us,
            *imu.accel_body_m_s2,
            *imu.gyro_rad_s,
            *mag,
            baro.pressure_pa / 100.0,
            0.0,
            baro.alt_amsl_m,
            baro.temperature_c,
            0x1FFF,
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

    def estimator_status(self, sim_us: int) -> mav.MAVLink_message:
        est = self.v.estimate
        flags = 0
        if est.attitude_valid:
            flags |= mav.ESTIMATOR_ATTITUDE
        if est.local_position_valid:
            flags |= (
                mav.ESTIMATOR_VELOCITY_HORIZ
                | mav.ESTIMATOR_VELOCITY_VERT
                | mav.ESTIMATOR_POS_HORIZ_REL
                | mav.ESTIMATOR_POS_VERT_ABS
            )
        if est.global_position_valid:
            flags |= mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_PRED_POS_HORIZ_ABS
        st = self.v.estimator.status()
        if st is None:  # truth mode: nothing is rejected
            ratios = (0.0, 0.0, 0.0, 0.0)
        else:
            ratios = (st.vel_ratio, st.pos_horiz_ratio, st.pos_vert_ratio, st.mag_ratio)
            if st.pos_horiz_ratio > 1.0:
                flags |= mav.ESTIMATOR_GPS_GLITCH
            if not st.gnss_aiding:
                flags |= mav.ESTIMATOR_CONST_POS_MODE
        return mav.MAVLink_estimator_status_message(
            sim_us,
            flags,
            *ratios,
            0.0,
            0.0,
            est.eph_m,
            est.epv_m,
        )

    def wind_cov(self, sim_us: int) -> mav.MAVLink_message:
        """The drag-based wind estimate (autopilot.estimation.estimator.DragWindEstimator): NaN
        (unknown, as MAVLink asks) until it has settled in flight; vertical wind is not
        estimated (NaN)."""
        we_ = self.v.wind_estimator
        est = self.v.estimate
        alt = self.v.config.home.alt_m - est.pos_ned_m[2]
        nan = math.nan
        if not we_.valid:
            return mav.MAVLink_wind_cov_message(sim_us, nan, nan, nan, nan, nan, alt, nan, nan)
        wn, we, _ = we_.wind_ned_m_s
        var = self.v.estimator.variances()
        evh = math.sqrt(var[3] + var[4]) if var is not None else 0.0
        return mav.MAVLink_wind_cov_message(
            sim_us, wn, we, nan, we_.variability_m_s**2, nan, alt, we_.accuracy_m_s(evh), nan
        )

    def vibration(self, sim_us: int) -> mav.MAVLink_message:
        return mav.MAVLink_vibration_message(sim_us, 0.01, 0.01, 0.01, 0, 0, 0)

    def servo_output_raw(self, sim_us: int) -> mav.MAVLink_message:
        pwm = [round(1000 + 1000 * d) if self.v.commander.armed else 900 for d in self.v.duty]
        return mav.MAVLink_servo_output_raw_message(
            sim_us & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )

    # -------------------------------------------------------------- mission
    def mission_current(self, sim_us: int) -> mav.MAVLink_message:
        c = self.v.commander
        return mav.MAVLink_mission_current_message(
            c.mission_seq_current,
            c.mission_total,
            c.mission_state,
            1 if c.main_mode == 4 and c.sub_mode == 4 else 0,
        )

    def mission_item_reached(self, seq: int) -> mav.MAVLink_message:
        return mav.MAVLink_mission_item_reached_message(seq)

    def extended_sys_state(self, sim_us: int) -> mav.MAVLink_message:
        return _ESS(mav.MAV_VTOL_STATE_UNDEFINED, self.v.commander.landed_state)

    def _payload_extended_sys_state(self, sim_us: int) -> bytes:
        return _ESS_PACK(mav.MAV_VTOL_STATE_UNDEFINED, self.v.commander.landed_state)

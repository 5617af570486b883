"""The flight as a PX4 ULog (``flight.ulg``): PX4's topic and field names, so Flight Review,
PlotJuggler and pyulog open it as they open a PX4 log.

What the flight stack knows comes from the ``TelemetryView`` (the same read-only view that
MAVLink telemetry reads: estimate, setpoint, GNSS fix, battery estimate, commander state,
actuator duty). The simulator's truth goes only into the ``*_groundtruth`` topics, as PX4
SITL logs them. Topics are written at the outer-loop rate or slower (see ``RATE_DIVIDERS``);
the file is streamed and flushed by the caller once a wall second, so it survives a crash.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Final, Protocol

from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.geodesy import GeoOrigin
from autopilot.mavlink.telemetry.view import TelemetryView
from autopilot.msg.estimate import Estimate
from autopilot.msg.sensors import GnssFix
from autopilot.params.registry import ParamStore
from autopilot.sitl.ulog_writer import UlogTopic, UlogWriter

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

NAV_STATE: Final[dict[FlightMode, int]] = {
    FlightMode.MANUAL: 0,
    FlightMode.ALTCTL: 1,
    FlightMode.POSCTL: 2,
    FlightMode.MISSION: 3,
    FlightMode.LOITER: 4,
    FlightMode.RTL: 5,
    FlightMode.ACRO: 10,
    FlightMode.OFFBOARD: 14,
    FlightMode.STABILIZED: 15,
    FlightMode.TAKEOFF: 17,
    FlightMode.LAND: 18,
    FlightMode.FOLLOW_TARGET: 19,
    FlightMode.ORBIT: 21,
}
"""PX4's vehicle_status.nav_state for each flight mode (vehicle_status.msg)."""
_MODE_BY_MAIN_SUB: Final = {m.value: m for m in FlightMode}

ARMING_STATE_DISARMED: Final = 1
ARMING_STATE_ARMED: Final = 2
VEHICLE_TYPE_ROTARY_WING: Final = 1
MAV_TYPE_HEXAROTOR: Final = 13
ACTUATOR_OUTPUTS: Final = 16
MOTOR_CONTROLS: Final = 12
PWM_MIN_US: Final = 1000.0
PWM_RANGE_US: Final = 1000.0

_LOCAL_POSITION: Final = [
    ("uint64_t", "timestamp"),
    ("uint64_t", "timestamp_sample"),
    ("bool", "xy_valid"),
    ("bool", "z_valid"),
    ("bool", "v_xy_valid"),
    ("bool", "v_z_valid"),
    ("float", "x"),
    ("float", "y"),
    ("float", "z"),
    ("float", "vx"),
    ("float", "vy"),
    ("float", "vz"),
    ("float", "heading"),
    ("bool", "xy_global"),
    ("bool", "z_global"),
    ("double", "ref_lat"),
    ("double", "ref_lon"),
    ("float", "ref_alt"),
    ("float", "eph"),
    ("float", "epv"),
]
_GLOBAL_POSITION: Final = [
    ("uint64_t", "timestamp"),
    ("uint64_t", "timestamp_sample"),
    ("double", "lat"),
    ("double", "lon"),
    ("float", "alt"),
    ("float", "eph"),
    ("float", "epv"),
]
_ATTITUDE: Final = [
    ("uint64_t", "timestamp"),
    ("uint64_t", "timestamp_sample"),
    ("float[4]", "q"),
]
_SENSOR_GPS: Final = [
    ("uint64_t", "timestamp"),
    ("uint64_t", "timestamp_sample"),
    ("double", "latitude_deg"),
    ("double", "longitude_deg"),
    ("double", "altitude_msl_m"),
    ("uint8_t", "fix_type"),
    ("float", "eph"),
    ("float", "epv"),
    ("float", "hdop"),
    ("float", "vdop"),
    ("float", "vel_m_s"),
    ("float", "vel_n_m_s"),
    ("float", "vel_e_m_s"),
    ("float", "vel_d_m_s"),
    ("float", "cog_rad"),
    ("bool", "vel_ned_valid"),
    ("uint8_t", "satellites_used"),
]
TOPIC_FIELDS: Final[dict[str, list[tuple[str, str]]]] = {
    "vehicle_local_position": _LOCAL_POSITION,
    "vehicle_global_position": _GLOBAL_POSITION,
    "vehicle_attitude": _ATTITUDE,
    "vehicle_angular_velocity": [
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("float[3]", "xyz"),
    ],
    "vehicle_local_position_setpoint": [
        ("uint64_t", "timestamp"),
        ("float", "x"),
        ("float", "y"),
        ("float", "z"),
        ("float", "yaw"),
        ("float", "yawspeed"),
        ("float", "vx"),
        ("float", "vy"),
        ("float", "vz"),
        ("float[3]", "acceleration"),
        ("float[3]", "thrust"),
    ],
    "vehicle_attitude_setpoint": [
        ("uint64_t", "timestamp"),
        ("float[4]", "q_d"),
        ("float[3]", "thrust_body"),
    ],
    "actuator_outputs": [
        ("uint64_t", "timestamp"),
        ("uint32_t", "noutputs"),
        (f"float[{ACTUATOR_OUTPUTS}]", "output"),
    ],
    "actuator_motors": [
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("uint16_t", "reversible_flags"),
        (f"float[{MOTOR_CONTROLS}]", "control"),
    ],
    "vehicle_gps_position": _SENSOR_GPS,
    "sensor_gps": _SENSOR_GPS,
    "battery_status": [
        ("uint64_t", "timestamp"),
        ("bool", "connected"),
        ("float", "voltage_v"),
        ("float", "current_a"),
        ("float", "discharged_mah"),
        ("float", "remaining"),
        ("uint8_t", "cell_count"),
    ],
    "vehicle_status": [
        ("uint64_t", "timestamp"),
        ("uint8_t", "arming_state"),
        ("uint8_t", "nav_state"),
        ("uint8_t", "vehicle_type"),
        ("uint8_t", "system_type"),
        ("uint8_t", "system_id"),
        ("uint8_t", "component_id"),
        ("bool", "failsafe"),
    ],
    "vehicle_land_detected": [
        ("uint64_t", "timestamp"),
        ("bool", "landed"),
    ],
    "estimator_status": [
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("float", "pos_horiz_accuracy"),
        ("float", "pos_vert_accuracy"),
        ("float", "hdg_test_ratio"),
        ("float", "vel_test_ratio"),
        ("float", "pos_test_ratio"),
        ("float", "hgt_test_ratio"),
    ],
    "vehicle_local_position_groundtruth": _LOCAL_POSITION,
    "vehicle_global_position_groundtruth": _GLOBAL_POSITION,
    "vehicle_attitude_groundtruth": _ATTITUDE,
}
"""Each topic with the subset of PX4's fields (same names, types and units) we can fill."""

FAST_DIVIDER: Final = 2
"""Attitude, body rates and attitude setpoint: every 2nd outer tick (25 Hz; PX4's default
logger profile logs them every 50 ms)."""
POSITION_DIVIDER: Final = 5
"""Local position, its setpoint, actuators and ground truth: 10 Hz (PX4: 100 ms)."""
SLOW_DIVIDER: Final = 10
"""Global position, status, land detector, battery and estimator status: 5 Hz (PX4: 200 ms).
GNSS is logged on each new fix."""


class GroundTruth(Protocol):
    """The simulator's state as the groundtruth topics read it (the plant state is one)."""

    @property
    def pos_ned_m(self) -> Vec3: ...
    @property
    def vel_ned_m_s(self) -> Vec3: ...
    @property
    def quat_wxyz(self) -> Quat: ...


def _finite(x: float) -> float:
    return x if math.isfinite(x) else math.nan


class UlogRecorder:
    """Writes one ULog sample set per outer tick from the stack's view (and truth)."""

    def __init__(
        self,
        path: Path,
        view: TelemetryView,
        params: ParamStore,
        truth: Callable[[], GroundTruth],
        start_unix_us: int,
        sys_name: str = "hexsitl",
    ) -> None:
        self._view = view
        self._truth = truth
        self._params = params
        self._origin: GeoOrigin = view.origin
        self._writer = UlogWriter(path, 0)
        self.path = path
        w = self._writer
        self._topics: dict[str, UlogTopic] = {n: w.define(n, f) for n, f in TOPIC_FIELDS.items()}
        w.info("sys_name", sys_name)
        w.info("ver_hw", "SITL")
        w.info("sys_mcu", "hexsitl (Python)")
        w.info("time_ref_utc", "0")
        w.info("sys_uuid", f"hexsitl-{view.sysid}")
        self._start_unix_us = start_unix_us
        for name in params.names():
            w.param(name, params.get(name), params.definition(name).is_int)
        w.begin_data()
        w.log(0, f"hexsitl: logging started, sysid {view.sysid}")
        params.on_change(self._on_param_change)
        self._count = 0
        self._last_fix_us = -1
        self._last_truth: GroundTruth | None = None

    def _on_param_change(self, name: str, value: float) -> None:
        self._writer.param(name, value, self._params.definition(name).is_int)

    def log_text(self, now_us: int, text: str, severity: int = 6) -> None:
        """A console line (as PX4's logger keeps its mavlink_log messages); ``severity`` is
        MAVLink's MAV_SEVERITY, which ULog writes as the ASCII digit of the same level."""
        self._writer.log(now_us, text, ord("0") + max(0, min(7, severity)))

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()

    def record(self, now_us: int) -> None:
        """Log the topics due at outer tick ``now_us`` (see the dividers above)."""
        n = self._count
        self._count = n + 1
        v = self._view
        fix = v.gnss
        if fix is not None and fix.time_us != self._last_fix_us:
            self._last_fix_us = fix.time_us
            row = _gps_row(now_us, fix)
            self._writer.write(self._topics["vehicle_gps_position"], row)
            self._writer.write(self._topics["sensor_gps"], row)
        if n % FAST_DIVIDER:
            return
        est = v.estimate()
        ts = est.time_us if est.time_us > 0 else now_us
        self._write_attitude(now_us, ts, est)
        if n % POSITION_DIVIDER == 0:
            self._write_position(now_us, ts, est)
        if n % SLOW_DIVIDER == 0:
            self._write_slow(now_us, ts, est)

    def _write_attitude(self, now_us: int, ts: int, est: Estimate) -> None:
        t = self._topics
        w = self._writer
        w.write(t["vehicle_attitude"], (now_us, ts, *est.quat_wxyz))
        w.write(t["vehicle_angular_velocity"], (now_us, ts, *est.rates_body_rad_s))
        ctrl = self._view.controller
        w.write(
            t["vehicle_attitude_setpoint"],
            (now_us, *ctrl.attitude_target_quat, 0.0, 0.0, -ctrl.thrust_target),
        )

    def _write_position(self, now_us: int, ts: int, est: Estimate) -> None:
        t = self._topics
        w = self._writer
        v = self._view
        o = self._origin
        lp_ok = est.local_position_valid
        gp_ok = est.global_position_valid
        w.write(
            t["vehicle_local_position"],
            (now_us, ts, lp_ok, lp_ok, lp_ok, lp_ok, *est.pos_ned_m, *est.vel_ned_m_s,
             est.yaw_rad, gp_ok, gp_ok, o.lat_deg, o.lon_deg, o.alt_m, est.eph_m, est.epv_m),
        )  # fmt: skip
        sp = v.setpoint
        w.write(
            t["vehicle_local_position_setpoint"],
            (now_us, *sp.pos_ned_m, _finite(sp.yaw_rad), _finite(sp.yaw_rate_rad_s),
             *sp.vel_ned_m_s, *sp.acc_ned_m_s2, 0.0, 0.0, -sp.thrust),
        )  # fmt: skip
        duty = v.actuator_duty
        n_out = min(len(duty), ACTUATOR_OUTPUTS)
        pwm = [PWM_MIN_US + PWM_RANGE_US * d for d in duty[:n_out]]
        pwm += [0.0] * (ACTUATOR_OUTPUTS - n_out)
        w.write(t["actuator_outputs"], (now_us, n_out, *pwm))
        n_mot = min(len(duty), MOTOR_CONTROLS)
        motors = list(duty[:n_mot]) + [math.nan] * (MOTOR_CONTROLS - n_mot)
        w.write(t["actuator_motors"], (now_us, now_us, 0, *motors))
        truth = self._truth()
        self._last_truth = truth
        w.write(
            t["vehicle_local_position_groundtruth"],
            (now_us, now_us, True, True, True, True, *truth.pos_ned_m, *truth.vel_ned_m_s,
             _yaw_of(truth.quat_wxyz), True, True, o.lat_deg, o.lon_deg, o.alt_m, 0.0, 0.0),
        )  # fmt: skip
        w.write(t["vehicle_attitude_groundtruth"], (now_us, now_us, *truth.quat_wxyz))

    def _write_slow(self, now_us: int, ts: int, est: Estimate) -> None:
        t = self._topics
        w = self._writer
        v = self._view
        o = self._origin
        lat, lon, alt = o.to_geodetic(*est.pos_ned_m)
        w.write(t["vehicle_global_position"], (now_us, ts, lat, lon, alt, est.eph_m, est.epv_m))
        truth = self._last_truth
        if truth is not None:
            lat, lon, alt = o.to_geodetic(*truth.pos_ned_m)
            w.write(t["vehicle_global_position_groundtruth"], (now_us, now_us, lat, lon, alt, 0, 0))
        status = v.estimator.status()
        ratios = (
            (status.mag_ratio, status.vel_ratio, status.pos_horiz_ratio, status.pos_vert_ratio)
            if status is not None
            else (math.nan,) * 4
        )
        w.write(t["estimator_status"], (now_us, ts, est.eph_m, est.epv_m, *ratios))
        self._write_status(now_us)

    def _write_status(self, now_us: int) -> None:
        v = self._view
        t = self._topics
        w = self._writer
        c = v.commander
        mode = _MODE_BY_MAIN_SUB.get((c.main_mode, c.sub_mode))
        nav_state = NAV_STATE.get(mode, 0) if mode is not None else 0
        w.write(
            t["vehicle_status"],
            (now_us, ARMING_STATE_ARMED if c.armed else ARMING_STATE_DISARMED, nav_state,
             VEHICLE_TYPE_ROTARY_WING, MAV_TYPE_HEXAROTOR, v.sysid, 1, False),
        )  # fmt: skip
        w.write(t["vehicle_land_detected"], (now_us, c.landed_state == 1))
        b = v.battery
        remaining = b.remaining_frac()
        w.write(
            t["battery_status"],
            (now_us, math.isfinite(b.voltage_v), b.voltage_v, b.current_a, b.consumed_mah,
             remaining, b.cells),
        )  # fmt: skip


def _yaw_of(q: Quat) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _gps_row(now_us: int, fix: GnssFix) -> tuple[object, ...]:
    vn, ve, vd = fix.vel_ned_m_s
    return (
        now_us,
        fix.time_us,
        fix.lat_deg,
        fix.lon_deg,
        fix.alt_amsl_m,
        fix.fix_type,
        fix.eph_m,
        fix.epv_m,
        fix.hdop,
        fix.vdop,
        math.hypot(vn, ve),
        vn,
        ve,
        vd,
        fix.cog_rad,
        fix.fix_type >= 3,
        fix.satellites,
    )

"""Telemetry reports what the flight stack knows: built over a fake view (no vehicle, no
simulator), and in an in-process vehicle for the stack's own checks (motor-failure
detector, IMU freshness, vibration, the GNSS fix)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass, field, replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.lib.geodesy import PX4_SITL_HOME, GeoOrigin
from autopilot.mavlink.codec import Codec
from autopilot.mavlink.telemetry import VehicleTelemetry, VibrationMonitor
from autopilot.mavlink.telemetry.health import PRESENT
from autopilot.msg.estimate import Estimate, Quat, Vec3
from autopilot.msg.fault import (
    FAILURE_UNIT_SENSOR_ACCEL,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SYSTEM_MOTOR,
)
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.failures import FAILURE_TYPE_GARBAGE, FAILURE_TYPE_OFF, FAILURE_TYPE_OK
from tests.unit.test_failure_injection import send_command
from tests.unit.test_motor_failure_landing import airborne_vehicle

G = 9.80665
NOW_US = 10_000_000
S = mav  # MAV_SYS_STATUS_* bits


# ---- a fake view: plain objects, no vehicle, no sim ------------------------------------
@dataclass
class FakeCommander:
    armed: bool = False
    base_mode: int = 81
    custom_mode: int = 0x03040000
    main_mode: int = 4
    sub_mode: int = 3
    system_status: int = mav.MAV_STATE_STANDBY
    landed_state: int = mav.MAV_LANDED_STATE_ON_GROUND
    home_valid: bool = True
    home_ned_m: Vec3 = (0.0, 0.0, 0.0)
    home_lat_deg: float = PX4_SITL_HOME.lat_deg
    home_lon_deg: float = PX4_SITL_HOME.lon_deg
    home_alt_m: float = PX4_SITL_HOME.alt_m
    mission_seq_current: int = 0
    mission_total: int = 0
    mission_state: int = 0
    refusal: str | None = None

    def arming_refusal(self, est: Estimate, now_us: int) -> str | None:
        return self.refusal


@dataclass
class FakeController:
    attitude_target_quat: Quat = (1.0, 0.0, 0.0, 0.0)
    rates_target: Vec3 = (0.0, 0.0, 0.0)
    thrust_target: float = 0.0
    failed_motor_mask: int = 0


class FakeEstimator:
    def status(self) -> None:
        return None

    def variances(self) -> None:
        return None


@dataclass
class FakeWind:
    valid: bool = False
    wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0)
    variability_m_s: float = 0.0

    def accuracy_m_s(self, evh_m_s: float) -> float:
        return evh_m_s


@dataclass
class FakeVibration:
    vibration_m_s2: Vec3 = (0.0, 0.0, 0.0)
    clipping: int = 0


@dataclass
class FakeBattery:
    voltage_v: float = 16.0
    current_a: float = 1.5
    consumed_mah: float = 125.0
    cells: int = 4
    frac: float = 0.9

    def remaining_frac(self) -> float:
        return self.frac


def _estimate() -> Estimate:
    return Estimate(
        time_us=NOW_US, pos_ned_m=(10.0, -5.0, -20.0), vel_ned_m_s=(1.0, 2.0, -0.5),
        quat_wxyz=(1.0, 0.0, 0.0, 0.0), roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.5,
        rates_body_rad_s=(0.0, 0.0, 0.0), accel_body_m_s2=(0.0, 0.0, -G),
    )  # fmt: skip


def _fix(time_us: int = NOW_US - 100_000, fix_type: int = 3, satellites: int = 14) -> GnssFix:
    return GnssFix(
        time_us=time_us, lat_deg=47.3978, lon_deg=8.5456, alt_amsl_m=508.0,
        vel_ned_m_s=(3.0, 4.0, 0.0), fix_type=fix_type, satellites=satellites, eph_m=0.9,
        epv_m=1.4, hdop=0.8, vdop=1.1, cog_rad=0.6435,
    )  # fmt: skip


FRESH_IMU = ImuSample(NOW_US, (0.0, 0.0, -G), (0.0, 0.0, 0.0))
FRESH_BARO = BaroSample(NOW_US - 20_000, 101000.0, 15.0, 508.0)
FRESH_MAG = MagSample(NOW_US - 20_000, (0.2, 0.0, 0.4))
IDLE = Setpoint(ControlMode.IDLE)


@dataclass
class FakeView:
    sysid: int = 1
    origin: GeoOrigin = PX4_SITL_HOME
    now_us: int = NOW_US
    est: Estimate = field(default_factory=_estimate)
    imu: ImuSample = FRESH_IMU
    baro: BaroSample = FRESH_BARO
    mag: MagSample = FRESH_MAG
    gnss: GnssFix | None = field(default_factory=_fix)
    setpoint: Setpoint = IDLE
    actuator_duty: tuple[float, ...] = (0.5,) * 6
    commander: FakeCommander = field(default_factory=FakeCommander)
    controller: FakeController = field(default_factory=FakeController)
    estimator: FakeEstimator = field(default_factory=FakeEstimator)
    wind: FakeWind = field(default_factory=FakeWind)
    vibration: FakeVibration = field(default_factory=FakeVibration)
    battery: FakeBattery = field(default_factory=FakeBattery)
    params: dict[str, float] = field(
        default_factory=lambda: {"BAT_CRIT_THR": 0.07, "BAT_LOW_THR": 0.15}
    )

    def estimate(self) -> Estimate:
        return self.est

    def param(self, name: str) -> float:
        return self.params[name]


def health(view: FakeView) -> int:
    msg = VehicleTelemetry(view).sys_status(view.now_us)
    assert msg.onboard_control_sensors_present == PRESENT
    assert msg.onboard_control_sensors_enabled == PRESENT
    return int(msg.onboard_control_sensors_health)


# ---- over the fake view ------------------------------------------------------------------
def test_every_message_builds_over_a_fake_view_and_frames() -> None:
    view = FakeView()
    tel = VehicleTelemetry(view)
    built = 0
    for msg_id in sorted(tel.supported()):
        msg = tel.build(msg_id, NOW_US)
        assert msg is not None, msg_id
        Codec(1, 1).encode(msg)  # every field fits its type
        built += 1
    assert built == len(tel.supported()) == 25
    for msg_id, (payload, crc_extra) in tel.payload_builders().items():
        msg = tel.build(msg_id, NOW_US)
        assert msg is not None
        fast = Codec(1, 1).encode_payload(msg_id, crc_extra, payload(NOW_US))
        assert fast == Codec(1, 1).encode(msg)


def test_position_comes_from_the_estimate() -> None:
    view = FakeView()
    tel = VehicleTelemetry(view)
    gpi = tel.build(mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, NOW_US)
    lat, lon, alt = PX4_SITL_HOME.to_geodetic(10.0, -5.0, -20.0)
    assert (gpi.lat, gpi.lon) == (round(lat * 1e7), round(lon * 1e7))
    assert gpi.alt == round(alt * 1000) == 508_000  # 488 m home + 20 m up
    assert gpi.relative_alt == 20_000 and (gpi.vx, gpi.vy, gpi.vz) == (100, 200, -50)
    assert gpi.hdg == round(math.degrees(0.5) * 100)  # 28.65 deg
    altitude = tel.build(mav.MAVLINK_MSG_ID_ALTITUDE, NOW_US)
    assert altitude.altitude_amsl == pytest.approx(508.0)


def test_all_healthy_when_every_check_passes() -> None:
    assert health(FakeView()) == PRESENT


@pytest.mark.parametrize(
    ("change", "cleared"),
    [
        # the IMU sample is 0.2 s old (> 0.1 s): gyro, rate control and accel
        ({"imu": ImuSample(NOW_US - 200_000, (0.0, 0.0, -G), (0.0, 0.0, 0.0))},
         S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
         | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
        ({"mag": MagSample(NOW_US - 600_000, (0.2, 0.0, 0.4))}, S.MAV_SYS_STATUS_SENSOR_3D_MAG),
        # baro silent: the altitude control bit still holds on the valid local position
        ({"baro": BaroSample(NOW_US - 600_000, 101000.0, 15.0, 508.0)},
         S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
        ({"gnss": None}, S.MAV_SYS_STATUS_SENSOR_GPS),
        ({"gnss": _fix(time_us=NOW_US - 2_000_000)}, S.MAV_SYS_STATUS_SENSOR_GPS),  # stale
        ({"gnss": _fix(fix_type=0, satellites=0)}, S.MAV_SYS_STATUS_SENSOR_GPS),
        ({"battery": FakeBattery(frac=0.05)}, S.MAV_SYS_STATUS_SENSOR_BATTERY),
        ({"controller": FakeController(failed_motor_mask=0b000100)},
         S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS),
        ({"commander": FakeCommander(refusal="Arming denied: no GPS")},
         S.MAV_SYS_STATUS_PREARM_CHECK),
    ],
)  # fmt: skip
def test_each_check_clears_its_own_bit(change: dict[str, object], cleared: int) -> None:
    assert health(replace(FakeView(), **change)) == PRESENT & ~cleared


@pytest.mark.parametrize(
    ("flag", "cleared"),
    [
        ("gyro_healthy",
         S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL),
        ("accel_healthy", S.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
        ("mag_healthy", S.MAV_SYS_STATUS_SENSOR_3D_MAG),
        ("baro_healthy", S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
        ("gps_healthy", S.MAV_SYS_STATUS_SENSOR_GPS),  # the EKF rejects the fixes
        ("global_position_valid", S.MAV_SYS_STATUS_SENSOR_GPS),
        ("attitude_valid", S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
         | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION),
        ("local_position_valid", S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL),
    ],
)  # fmt: skip
def test_the_estimates_flags_clear_their_bits(flag: str, cleared: int) -> None:
    view = FakeView()
    view.est = replace(view.est, **{flag: False})
    assert health(view) == PRESENT & ~cleared


def test_altitude_control_needs_a_baro_or_a_local_position() -> None:
    view = FakeView(baro=BaroSample(0, 101000.0, 15.0, 508.0))
    view.est = replace(view.est, local_position_valid=False)
    bits = health(view)
    assert not bits & S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    assert not bits & S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE


def test_gps_messages_carry_the_fix_and_only_the_fix() -> None:
    view = FakeView()
    tel = VehicleTelemetry(view)
    raw = tel.gps_raw_int(NOW_US)
    assert raw.time_usec == NOW_US - 100_000  # the fix's own measurement time
    assert (raw.fix_type, raw.satellites_visible) == (3, 14)
    assert (raw.lat, raw.lon, raw.alt) == (473978000, 85456000, 508000)
    assert (raw.eph, raw.epv, raw.h_acc, raw.v_acc) == (80, 110, 900, 1400)
    # ground speed hypot(3, 4) = 5 m/s; course atan2(4, 3) = 0.6435 rad = 36.87 deg
    assert raw.vel == 500 and raw.cog == 3687
    st = tel.gps_status(NOW_US)
    assert st.satellites_visible == 14
    # the fix carries no per-satellite data: the arrays say "no information"
    for arr in (st.satellite_prn, st.satellite_used, st.satellite_elevation,
                st.satellite_azimuth, st.satellite_snr):  # fmt: skip
        assert list(arr) == [0] * 20


def test_gps_status_follows_the_fix() -> None:
    view = FakeView(gnss=None)
    tel = VehicleTelemetry(view)
    assert tel.gps_status(NOW_US).satellites_visible == 0  # no fix message yet
    assert tel.gps_raw_int(NOW_US).fix_type == mav.GPS_FIX_TYPE_NO_FIX
    view.gnss = _fix(satellites=9)
    assert tel.gps_status(NOW_US).satellites_visible == 9
    view.gnss = _fix(fix_type=0, satellites=0)  # lost: the receiver still reports
    assert tel.gps_status(NOW_US).satellites_visible == 0
    assert tel.gps_raw_int(NOW_US).fix_type == mav.GPS_FIX_TYPE_NO_FIX  # 1, not NO_GPS (0)


def test_vibration_message_is_the_views_check() -> None:
    view = FakeView(vibration=FakeVibration((0.25, 0.5, 1.5), 7))
    msg = VehicleTelemetry(view).vibration(NOW_US)
    assert (msg.vibration_x, msg.vibration_y, msg.vibration_z) == (0.25, 0.5, 1.5)
    assert (msg.clipping_0, msg.clipping_1, msg.clipping_2) == (7, 0, 0)


def test_battery_fields_come_from_the_battery_view() -> None:
    view = FakeView(battery=FakeBattery(voltage_v=15.2, current_a=12.34, consumed_mah=812.4,
                                        cells=4, frac=0.12))  # fmt: skip
    tel = VehicleTelemetry(view)
    sys_status = tel.sys_status(NOW_US)
    assert (sys_status.voltage_battery, sys_status.current_battery) == (15200, 1234)
    assert sys_status.battery_remaining == 12
    bat = tel.build(mav.MAVLINK_MSG_ID_BATTERY_STATUS, NOW_US)
    assert list(bat.voltages[:5]) == [3800, 3800, 3800, 3800, 65535]  # 15.2 V / 4 cells
    assert bat.current_consumed == 812
    assert bat.charge_state == mav.MAV_BATTERY_CHARGE_STATE_LOW  # 0.12 < BAT_LOW_THR 0.15
    assert tel.battery_remaining_frac() == 0.12


def test_telemetry_imports_nothing_of_the_simulator() -> None:
    code = (
        "import sys, autopilot.mavlink.telemetry\n"
        "bad = sorted(m for m in sys.modules if m == 'sim' or m.startswith('sim.'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr


# ---- the vibration monitor ----------------------------------------------------------------
DT_S = 0.004  # the 250 Hz IMU


def _feed(mon: VibrationMonitor, accel: np.ndarray, t0_us: int = 0) -> None:
    for k, a in enumerate(accel):
        mon.push(ImuSample(t0_us + k * 4000, (float(a[0]), float(a[1]), float(a[2])), (0.0,) * 3))


def test_vibration_at_rest_is_the_noise_floor() -> None:
    # the default IMU's white noise: 0.004 m/s^2/rtHz x sqrt(250 Hz) = 0.063 m/s^2 per axis;
    # the high-pass keeps (1 - a) sqrt(1 + a / (2 - a)) = 0.914 of it (a = 0.112): 0.058,
    # +-11 % (1 sigma) from the 2 Hz low-pass's short average of the squares
    rng = np.random.default_rng(1)
    n = 250
    accel = np.array([0.0, 0.0, -G]) + rng.normal(0.0, 0.063, (n, 3))
    mon = VibrationMonitor(DT_S)
    _feed(mon, accel)
    vib = mon.vibration_m_s2
    assert all(0.035 < v < 0.085 for v in vib), vib  # the noise floor: no vibration
    assert mon.clipping == 0


def test_vibration_rises_with_an_injected_vibration() -> None:
    # 5 m/s^2 at 80 Hz on x (a rotor-rate vibration): RMS 5 / sqrt(2) = 3.54 m/s^2; the
    # discrete high-pass (1 - a)(1 - z^-1) / (1 - (1 - a) z^-1), a = 0.112, has gain 0.940
    # at z = exp(j 2 pi 80 x 0.004): 3.32 m/s^2
    rng = np.random.default_rng(2)
    t = np.arange(500) * DT_S
    accel = np.array([0.0, 0.0, -G]) + rng.normal(0.0, 0.063, (500, 3))
    accel[:, 0] += 5.0 * np.sin(2 * math.pi * 80.0 * t)
    mon = VibrationMonitor(DT_S)
    _feed(mon, accel)
    vx, vy, vz = mon.vibration_m_s2
    assert vx == pytest.approx(3.32, rel=0.05)
    assert vy < 0.1 and vz < 0.1  # the other axes stay at the noise floor


def test_clipping_counts_the_samples_at_full_scale() -> None:
    accel = np.tile([0.0, 0.0, -G], (100, 1))
    accel[10] = (16 * G, 0.0, -G)  # exactly full scale (+16 g) counts
    accel[20] = (0.0, -170.0, -G)  # beyond it (a driver would saturate) counts
    accel[30] = (0.0, 0.0, -15.9 * G)  # just inside does not
    mon = VibrationMonitor(DT_S)
    _feed(mon, accel)
    assert mon.clipping == 2
    # read again with nothing new: nothing counted twice
    assert mon.clipping == 2


def test_samples_pass_once_and_a_stale_repeat_is_ignored() -> None:
    mon = VibrationMonitor(DT_S)
    clip = ImuSample(4000, (200.0, 0.0, -G), (0.0,) * 3)
    for _ in range(5):  # an IMU that stopped: the stack sees the same sample again
        mon.push(clip)
    assert mon.clipping == 1
    mon.push(ImuSample(8000, (200.0, 0.0, -G), (0.0,) * 3))
    assert mon.clipping == 2


def test_reading_in_pieces_equals_reading_once() -> None:
    rng = np.random.default_rng(3)
    accel = np.array([0.0, 0.0, -G]) + rng.normal(0.0, 2.0, (250, 3))
    once, pieces = VibrationMonitor(DT_S), VibrationMonitor(DT_S)
    _feed(once, accel)
    for start in range(0, 250, 50):
        _feed(pieces, accel[start : start + 50], t0_us=start * 4000)
        _ = pieces.vibration_m_s2
    assert pieces.vibration_m_s2 == once.vibration_m_s2


# ---- in a vehicle: the stack's own checks -------------------------------------------------
def _bits(v: Vehicle) -> int:
    return int(v.telemetry.sys_status(v.now_us).onboard_control_sensors_health)


def test_motor_outputs_unhealthy_after_the_detector_flags_a_motor() -> None:
    v = airborne_vehicle(cruise=False)
    motors = mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert _bits(v) & motors
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 2) == 0
    assert _bits(v) & motors  # the plant lost it; the stack does not know yet
    v.run_for(0.5)  # detection takes ~112 ms (see test_motor_failure_landing)
    assert v.cascade.failed_motor_mask == 0b000010
    assert not _bits(v) & motors


def test_imu_off_clears_gyro_and_accel() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1)
    v.run_for(3.0)
    imu_bits = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    assert _bits(v) & imu_bits == imu_bits
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GYRO, FAILURE_TYPE_OFF, 0) == 0
    v.run_for(0.2)  # > IMU_TIMEOUT_US 0.1 s of the same, stale sample
    assert _bits(v) & imu_bits == 0
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GYRO, FAILURE_TYPE_OK, 0) == 0
    v.run_for(0.2)
    assert _bits(v) & imu_bits == imu_bits


def test_vehicle_vibration_at_rest_and_with_accel_garbage() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1)
    v.run_for(2.0)
    rest = v.telemetry.vibration(v.now_us)
    # on the ground, disarmed: the accelerometer's white noise only (sigma 0.063 m/s^2)
    assert max(rest.vibration_x, rest.vibration_y, rest.vibration_z) < 0.1
    assert rest.clipping_0 == 0
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_ACCEL, FAILURE_TYPE_GARBAGE, 0) == 0
    v.run_for(1.0)
    bad = v.telemetry.vibration(v.now_us)
    # uniform on +-160 m/s^2: RMS 160 / sqrt(3) = 92 m/s^2 per axis
    for level in (bad.vibration_x, bad.vibration_y, bad.vibration_z):
        assert level == pytest.approx(92.0, rel=0.25)
    # P(|a| >= 156.9) = 3.1 / 160 = 1.9 % per axis, ~5.7 % of samples: ~14 of 250
    assert 3 <= bad.clipping_0 <= 35


def test_gps_status_follows_the_vehicles_fix() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1)
    v.run_for(2.0)
    assert v.gnss is not None
    st = v.telemetry.gps_status(v.now_us)
    assert st.satellites_visible == v.gnss.satellites >= 4
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0) == 0
    v.run_for(0.5)
    assert v.telemetry.gps_status(v.now_us).satellites_visible == 0
    assert not _bits(v) & mav.MAV_SYS_STATUS_SENSOR_GPS


def test_the_vehicles_view_hands_telemetry_no_simulator_object() -> None:
    from autopilot.sitl.telemetry_adapter import StackTelemetryView

    v = Vehicle(VehicleConfig(links=1))
    v.run_for(1.0)
    view = StackTelemetryView(v, v.vibration)
    # every member but the battery (the plant's charge until a battery monitor plugs in,
    # wrapped in autopilot's PlantBattery) is a flight-stack object or a message
    names = [n for n in dir(StackTelemetryView) if not n.startswith("_")]
    assert "battery" in names and "commander" in names and "gnss" in names
    for name in names:
        if name == "param":  # a number by name
            continue
        value = getattr(view, name)
        if name == "estimate":
            value = value()
        module = type(value).__module__
        assert module == "builtins" or module.startswith("autopilot."), (name, module)

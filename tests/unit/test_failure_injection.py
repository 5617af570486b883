"""MAV_CMD_INJECT_FAILURE: who may inject what, and what each failure does to the samples."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from autopilot.commander.failure_injection import FailureInjector
from autopilot.commander.motor_failure_detector import MotorFailureDetector
from autopilot.control.airframe_params import geometry_from_store
from autopilot.control.gains import control_store
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import ACCEPTED, DENIED, UNSUPPORTED, CommandOutcome
from autopilot.msg.fault import (
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SYSTEM_BATTERY,
    FAILURE_UNIT_SYSTEM_MOTOR,
)
from autopilot.msg.sensors import GPS_FIX_TYPE_3D_FIX, GPS_FIX_TYPE_NO_FIX, BaroSample, ImuSample
from autopilot.params.registry import default_store
from autopilot.sitl.airframe import configure_airframe
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.failures import (
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
    baro_failed,
    battery_drop,
    imu_failed,
    motor_mask,
)
from sim.fault_injector import FaultInjector
from sim.plant import initial_state
from sim.vehicle_params import DEFAULT_VEHICLE

NAN = math.nan
_GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)


def send_command(v: Vehicle, command: int, *params: float) -> int:
    """COMMAND_LONG from a GCS through the vehicle's link; returns the COMMAND_ACK result."""
    p = [*params, *([NAN] * (7 - len(params)))]
    msg = mav.MAVLink_command_long_message(1, 1, command, 0, *p)
    v.receive(0, bytes(msg.pack(_GCS)), wall_us=v.now_us)
    for frame in v.outgoing(0, v.now_us):
        for m in mav.MAVLink(None).parse_buffer(frame) or []:
            if m.get_type() == "COMMAND_ACK" and m.command == command:
                return int(m.result)
    raise AssertionError(f"no COMMAND_ACK for {command}")


def _req(unit: float, ftype: float, instance: float = 0.0) -> CommandRequest:
    return CommandRequest(420, (unit, ftype, instance, NAN, NAN, NAN, NAN), False, 0, 255, 190, 0)


def decide(req: CommandRequest, enabled: bool) -> CommandOutcome:
    """The stack's answer with the simulator's injector as its sink (a fresh pair each)."""
    params = default_store()
    params.set("SYS_FAILURE_EN", 1 if enabled else 0)
    return FailureInjector(params, FaultInjector(np.random.default_rng(0))).handle(req)


def _vehicle(enabled: bool) -> Vehicle:
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1 if enabled else 0)
    v.run_for(2.0)
    return v


# --- the answer --------------------------------------------------------------------------
def test_inject_failure_is_denied_while_sys_failure_en_is_0() -> None:
    v = _vehicle(enabled=False)
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0) == DENIED
    assert not v.failures.active
    v.run_for(1.0)
    assert v.gnss is not None and v.gnss.fix_type == GPS_FIX_TYPE_3D_FIX


def test_inject_failure_is_accepted_with_sys_failure_en_1() -> None:
    v = _vehicle(enabled=True)
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0) == ACCEPTED
    assert v.failures.active


@pytest.mark.parametrize(
    ("unit", "ftype", "instance", "result"),
    [
        (FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_WRONG, 1, ACCEPTED),
        (FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_GARBAGE, 0, UNSUPPORTED),  # not simulated
        (FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 2, UNSUPPORTED),  # one receiver only
        (5, FAILURE_TYPE_OFF, 0, UNSUPPORTED),  # optical flow: none fitted
        (104, FAILURE_TYPE_OFF, 0, UNSUPPORTED),  # RC signal
        (FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 6, ACCEPTED),
        (FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 7, UNSUPPORTED),  # a hexacopter
        (FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_STUCK, 1, UNSUPPORTED),
        (FAILURE_UNIT_SYSTEM_BATTERY, FAILURE_TYPE_WRONG, 0, ACCEPTED),
        (FAILURE_UNIT_SENSOR_BARO, FAILURE_TYPE_OK, 0, ACCEPTED),  # restoring is always fine
        (FAILURE_UNIT_SENSOR_GYRO, 8, 0, UNSUPPORTED),  # beyond FAILURE_TYPE
    ],
)
def test_answer_per_unit_type_and_instance(
    unit: int, ftype: int, instance: int, result: int
) -> None:
    assert decide(_req(unit, ftype, instance), enabled=True).result == result
    assert decide(_req(unit, ftype, instance), enabled=False).result == DENIED


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3))
def test_any_params_get_an_answer_and_never_raise(p: list[float]) -> None:
    assert decide(_req(p[0], p[1], p[2]), enabled=True).result in (ACCEPTED, UNSUPPORTED)


# --- GNSS --------------------------------------------------------------------------------
def test_gps_off_gives_no_fix_and_ok_brings_it_back() -> None:
    v = _vehicle(enabled=True)
    assert v.gnss is not None and v.gnss.fix_type == GPS_FIX_TYPE_3D_FIX
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0) == ACCEPTED
    v.run_for(0.5)  # > one fix period + latency (0.1 s + 0.1 s)
    fix = v.gnss
    assert fix is not None
    assert fix.fix_type == GPS_FIX_TYPE_NO_FIX and fix.satellites == 0
    assert fix.time_us > v.now_us - 300_000  # still reported, at the receiver's rate
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OK, 0) == ACCEPTED
    v.run_for(0.5)
    assert v.gnss.fix_type == GPS_FIX_TYPE_3D_FIX and v.gnss.satellites >= 4


def test_gps_stuck_repeats_the_last_position_with_fresh_times() -> None:
    v = _vehicle(enabled=True)
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_STUCK, 0) == ACCEPTED
    v.run_for(0.3)
    a = v.gnss
    v.run_for(0.5)
    b = v.gnss
    assert a is not None and b is not None
    assert b.time_us - a.time_us == 500_000  # five 10 Hz fixes later
    assert (b.lat_deg, b.lon_deg, b.alt_amsl_m) == (a.lat_deg, a.lon_deg, a.alt_amsl_m)


def test_gps_wrong_puts_the_fix_71_m_off() -> None:
    v = _vehicle(enabled=True)
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_WRONG, 0) == ACCEPTED
    v.run_for(0.5)
    fix = v.gnss
    assert fix is not None
    n, e, _ = v.config.home.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
    # offset (50, 50) m: hypot = 70.7 m, plus the receiver's own ~1 m error on a resting vehicle
    assert math.hypot(n, e) == pytest.approx(70.7, abs=3.0)
    assert fix.fix_type == GPS_FIX_TYPE_3D_FIX


# --- other sensors and the plant ------------------------------------------------------------
def test_baro_wrong_reads_about_10_m_high() -> None:
    rng = np.random.default_rng(0)
    s = BaroSample(1000, 101325.0, 15.0, 0.0)
    out = baro_failed(s, s, FAILURE_TYPE_WRONG, rng)
    # dp/dh = -rho g = -1.225 x 9.80665 = -12.0 Pa/m at sea level: -120 Pa -> +10.0 m
    assert out.pressure_pa == 101205.0
    assert out.alt_amsl_m == pytest.approx(10.0, abs=0.05)


def test_imu_off_is_stale_stuck_freezes_garbage_stays_in_full_scale() -> None:
    rng = np.random.default_rng(0)
    last = ImuSample(1000, (0.1, 0.2, -9.8), (0.01, 0.02, 0.03))
    new = ImuSample(5000, (0.5, 0.5, -9.0), (1.0, 1.0, 1.0))
    assert imu_failed(new, last, FAILURE_TYPE_OFF, 0, rng) is last
    stuck = imu_failed(new, last, FAILURE_TYPE_STUCK, 0, rng)
    assert stuck == ImuSample(5000, (0.5, 0.5, -9.0), (0.01, 0.02, 0.03))
    for _ in range(100):
        g = imu_failed(new, last, 0, FAILURE_TYPE_GARBAGE, rng)
        assert g.gyro_rad_s == new.gyro_rad_s
        assert all(abs(a) <= 160.0 for a in g.accel_body_m_s2)  # +-16 g


def test_gyro_garbage_in_the_vehicle_changes_what_the_loops_see() -> None:
    v = _vehicle(enabled=True)
    assert send_command(v, 420, FAILURE_UNIT_SENSOR_GYRO, FAILURE_TYPE_GARBAGE, 1) == ACCEPTED
    v.run_for(0.1)
    assert max(abs(w) for w in v.imu.gyro_rad_s) > 1.0  # at rest a real gyro reads ~0


def test_motor_off_reaches_the_plant_mask_and_ok_restores_it() -> None:
    v = _vehicle(enabled=True)
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 3) == ACCEPTED
    assert v.failed_motor_mask == 0b000100
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, 5) == ACCEPTED
    assert v.failed_motor_mask == 0b010100
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OK, 3) == ACCEPTED
    assert v.failed_motor_mask == 0b010000


@given(st.integers(0, 63), st.integers(0, 6))
def test_motor_mask_fail_then_restore(mask: int, instance: int) -> None:
    failed = motor_mask(mask, instance, True)
    bits = 0b111111 if instance == 0 else 1 << (instance - 1)
    assert failed == mask | bits
    assert motor_mask(failed, instance, False) == mask & ~bits


def test_battery_wrong_loses_half_the_remaining_charge() -> None:
    s = replace(initial_state(DEFAULT_VEHICLE), charge_used_c=3000.0)
    # 5 Ah = 18000 C; remaining 15000 C; half lost: 3000 + 7500 = 10500 C used
    assert battery_drop(s, 18000.0, 0.5).charge_used_c == 10500.0


def test_battery_wrong_in_the_vehicle_draws_the_charge_down() -> None:
    v = _vehicle(enabled=True)
    cap_c = v.config.vehicle.battery.capacity_ah * 3600.0
    used = v.plant.charge_used_c
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_BATTERY, FAILURE_TYPE_WRONG, 0) == ACCEPTED
    assert v.plant.charge_used_c == pytest.approx(used + 0.5 * (cap_c - used))


# --- the detector on synthetic ESC telemetry ------------------------------------------------
GEOM = geometry_from_store(configure_airframe(control_store(), DEFAULT_VEHICLE))
V_BAT = 16.0


def _feed(fd: MotorFailureDetector, t_us: int, speed1: float, duty1: float) -> int:
    w = fd.expected_speed_rad_s(0.5, V_BAT)
    return fd.update(t_us, (speed1, w, w, w, w, w), (duty1, 0.5, 0.5, 0.5, 0.5, 0.5), V_BAT, True)


def test_expected_speed_at_full_duty_is_the_mixers() -> None:
    fd = MotorFailureDetector(GEOM)
    assert fd.expected_speed_rad_s(1.0, V_BAT) == pytest.approx(GEOM.omega_at_full_duty(V_BAT))
    assert fd.expected_speed_rad_s(0.0, V_BAT) == 0.0


def test_a_stopped_motor_is_declared_after_80_ms_not_before() -> None:
    fd = MotorFailureDetector(GEOM)
    for t in range(0, 80_000, 4000):  # 0 .. 76 ms: 20 samples at 250 Hz
        assert _feed(fd, t, 0.0, 0.5) == 0
    assert _feed(fd, 80_000, 0.0, 0.5) == 0b000001
    assert fd.land_requested and fd.detected_at_us == 80_000
    fd.update(84_000, (0.0,) * 6, (0.0,) * 6, V_BAT, False)  # disarmed
    assert fd.mask == 0 and not fd.land_requested


def test_a_motor_commanded_near_idle_or_turning_is_not_failed() -> None:
    fd = MotorFailureDetector(GEOM)
    w = fd.expected_speed_rad_s(0.5, V_BAT)
    for t in range(0, 1_000_000, 4000):
        _feed(fd, t, 0.0, 0.15)  # below FD_ACT_MOT_THR 0.2: a stopped rotor is plausible
    for t in range(1_000_000, 2_000_000, 4000):
        _feed(fd, t, 0.36 * w, 0.5)  # slow, but above 35 % of its command
    assert fd.mask == 0

"""A hexacopter that loses any one motor at 20 m lands upright near where it happened.

In-process Vehicle, driven through MAVLink as a ground station would: arm, take off to
20 m, optionally cruise north at 5 m/s, INJECT_FAILURE motor i OFF. The autopilot learns
of it only from ESC speeds (MotorFailureDetector), reallocates over five rotors and asks
to land; the test sends NAV_LAND when it does (the commander's own reaction is the
commander's business). Measured here (seed 0): detection 140 ms after the failure
(~32 ms for the dead rotor to fall below 35 % of its command, then 80 ms FD_ACT_MOT_TOUT,
on ESC telemetry frames 40 ms apart); max tilt 10-12 deg hovering, 18-24 deg cruising;
touchdown 0.4 m (hover) / 5.3-5.6 m (cruise, braking from 5 m/s) from the failure point.
"""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.failures import tilt_rad

NAN = math.nan
_GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)
FAILURE_UNIT_SYSTEM_MOTOR = 101
FAILURE_TYPE_OFF = 1


def send_command(v: Vehicle, command: int, *params: float) -> int:
    """COMMAND_LONG from a GCS; returns the COMMAND_ACK result."""
    p = [*params, *([NAN] * (7 - len(params)))]
    msg = mav.MAVLink_command_long_message(1, 1, command, 0, *p)
    v.receive(0, bytes(msg.pack(_GCS)), wall_us=v.now_us)
    for frame in v.outgoing(0, v.now_us):
        for m in mav.MAVLink(None).parse_buffer(frame) or []:
            if m.get_type() == "COMMAND_ACK" and m.command == command:
                return int(m.result)
    raise AssertionError(f"no COMMAND_ACK for {command}")


def airborne_vehicle(cruise: bool) -> Vehicle:
    """Armed, at 20 m, hovering over home or cruising north at 5 m/s."""
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1)
    v.params.set("MIS_TAKEOFF_ALT", 20.0)
    for _ in range(60):
        if v.commander.arming_refusal(v.estimate, v.now_us) is None:
            break
        v.run_for(0.5)
    assert send_command(v, 400, 1.0) == 0  # arm
    assert send_command(v, 22) == 0  # takeoff to MIS_TAKEOFF_ALT
    v.run_for(15.0)
    assert abs(v.truth_altitude_m() - 20.0) < 1.0
    if cruise:
        lat, lon, _ = v.config.home.to_geodetic(400.0, 0.0, 0.0)
        # DO_REPOSITION at 5 m/s, 400 m north, 20 m above home (AMSL in COMMAND_LONG)
        assert send_command(v, 192, 5.0, 1.0, 0.0, NAN, lat, lon, v.config.home.alt_m + 20) == 0
        v.run_for(12.0)
        assert abs(v.plant.vel_ned_m_s[0] - 5.0) < 0.2
    return v


def fail_motor_and_land(v: Vehicle, motor: int) -> dict[str, float]:
    """Inject the failure, land when the detector asks, return what happened."""
    assert send_command(v, 420, FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, motor) == 0
    n0, e0, _ = v.plant.pos_ned_m
    t0 = v.now_us
    max_tilt = 0.0
    detected_ms = NAN
    mask = 0
    while v.now_us - t0 < 60_000_000 and not (v.plant.on_ground and not v.commander.armed):
        v.tick()
        tilt = tilt_rad(v.plant.quat_wxyz)
        if tilt > max_tilt:
            max_tilt = tilt
        if v.motor_fd.land_requested:
            detected_ms = (v.motor_fd.detected_at_us - t0) / 1000.0
            mask = v.motor_fd.mask
            v.motor_fd.acknowledge()
            assert send_command(v, 21) == 0  # NAV_LAND at the current position
    n1, e1, _ = v.plant.pos_ned_m
    return {
        "detected_ms": detected_ms,
        "mask": float(mask),
        "max_tilt_deg": math.degrees(max_tilt),
        "final_tilt_deg": math.degrees(tilt_rad(v.plant.quat_wxyz)),
        "distance_m": math.hypot(n1 - n0, e1 - e0),
        "on_ground": float(v.plant.on_ground),
        "disarmed": float(not v.commander.armed),
    }


@pytest.mark.parametrize("cruise", [False, True], ids=["hover", "cruise5"])
@pytest.mark.parametrize("motor", [1, 2, 3, 4, 5, 6])
def test_one_motor_off_at_20_m_lands_upright_within_10_m(motor: int, cruise: bool) -> None:
    v = airborne_vehicle(cruise)
    out = fail_motor_and_land(v, motor)
    # the detector names the right motor within FD_ACT_MOT_TOUT (80 ms) + spin-down
    assert 50.0 <= out["detected_ms"] <= 200.0, out
    assert out["mask"] == 1 << (motor - 1), out
    assert out["max_tilt_deg"] < 60.0, out
    assert out["on_ground"] and out["disarmed"], out  # landed, and auto-disarmed after
    assert out["final_tilt_deg"] < 10.0, out
    assert out["distance_m"] < 10.0, out


def test_detector_stays_quiet_through_a_healthy_takeoff_cruise_and_landing() -> None:
    # the detector is always on, fed by the ESC telemetry (no failure injected here)
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("MIS_TAKEOFF_ALT", 20.0)
    v.run_for(1.0)
    assert send_command(v, 400, 1.0) == 0
    assert send_command(v, 22) == 0
    _run_checking_no_detection(v, 15.0)
    lat, lon, _ = v.config.home.to_geodetic(60.0, 60.0, 0.0)
    assert send_command(v, 192, 12.0, 1.0, 0.0, NAN, lat, lon, v.config.home.alt_m + 20) == 0
    _run_checking_no_detection(v, 15.0)
    assert send_command(v, 21) == 0
    _run_checking_no_detection(v, 40.0)
    assert v.landed_and_disarmed


def _run_checking_no_detection(v: Vehicle, seconds: float) -> None:
    end = v.now_us + round(seconds * 1e6)
    while v.now_us < end:
        v.tick()
        # (the mask is cleared on disarm, so it must be checked while flying)
        assert v.motor_fd.mask == 0, (v.now_us, v.plant.rotor_rad_s, v.duty)

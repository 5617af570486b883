"""Command results as PX4 gives them: arming checks, idempotent duplicates, refusals."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.commander.commander import Commander
from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
)
from autopilot.msg.mission_item import MissionItem
from autopilot.params.registry import default_store

try:
    from tests.unit.test_commander_sim import Sim, command, estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import Sim, command, estimate_at  # type: ignore[no-redef]

ARM, TAKEOFF, LAND, RTL, SET_MODE = 400, 22, 21, 20, 176
FORCE = 21196


def fresh_commander() -> Commander:
    return Commander(default_store(), PX4_SITL_HOME)


@pytest.mark.parametrize(
    ("flag", "text"),
    [
        ("gyro_healthy", "Arming denied: gyro sensor unhealthy"),
        ("accel_healthy", "Arming denied: accelerometer sensor unhealthy"),
        ("mag_healthy", "Arming denied: compass sensor unhealthy"),
        ("baro_healthy", "Arming denied: barometer sensor unhealthy"),
        ("attitude_valid", "Arming denied: attitude estimate invalid"),
        ("global_position_valid", "Arming denied: no global position"),  # Hold needs it
        ("gps_healthy", "Arming denied: no global position"),
    ],
)
def test_arming_refused_with_the_reason(flag: str, text: str) -> None:
    c = fresh_commander()
    unhealthy: dict[str, Any] = {flag: False}
    est = dataclasses.replace(estimate_at(), **unhealthy)
    out = c.handle_command(command(ARM, 1), est, 0)
    assert (out.result, out.text) == (TEMPORARILY_REJECTED, text)
    assert not c.armed


def test_force_arm_skips_the_checks() -> None:
    c = fresh_commander()
    out = c.handle_command(command(ARM, 1, FORCE), estimate_at(gyro_healthy=False), 0)
    assert out.result == ACCEPTED and c.armed


def test_arm_and_disarm_are_idempotent() -> None:
    c = fresh_commander()
    est = estimate_at()
    assert c.handle_command(command(ARM, 1), est, 0).result == ACCEPTED
    assert c.handle_command(command(ARM, 1), est, 500_000).result == ACCEPTED  # resend
    assert c.armed
    assert c.handle_command(command(ARM, 0), est, 1_000_000).result == ACCEPTED
    assert c.handle_command(command(ARM, 0), est, 1_500_000).result == ACCEPTED
    assert not c.armed


def test_armed_state_shows_in_heartbeat_fields() -> None:
    c = fresh_commander()
    est = estimate_at()
    assert (c.system_status, c.base_mode & 128) == (3, 0)  # STANDBY, not armed
    c.handle_command(command(ARM, 1), est, 0)
    assert (c.system_status, c.base_mode & 128) == (4, 128)  # ACTIVE, SAFETY_ARMED
    assert c.custom_mode == 0x03040000  # Hold after boot, as PX4 SITL without RC


def test_disarm_in_the_air_needs_force_and_force_kills() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    sim.do(command(TAKEOFF))
    sim.run(8)
    assert sim.alt_m > 2.0 and not sim.cmdr.landed
    assert sim.do(command(ARM, 0)) == TEMPORARILY_REJECTED
    assert "Disarming denied: not landed" in sim.texts
    assert sim.cmdr.armed
    assert sim.do(command(ARM, 0, FORCE)) == ACCEPTED  # kill
    assert not sim.cmdr.armed
    sim.run(2)
    assert sim.alt_m == 0.0  # fell


def test_unsupported_arm_param_is_denied() -> None:
    c = fresh_commander()
    assert c.handle_command(command(ARM, 3), estimate_at(), 0).result == DENIED


def test_takeoff_when_disarmed_is_rejected_with_a_text() -> None:
    c = fresh_commander()
    out = c.handle_command(command(TAKEOFF), estimate_at(), 0)
    assert (out.result, out.text) == (TEMPORARILY_REJECTED, "Takeoff denied: vehicle not armed")


def test_land_and_return_need_an_armed_vehicle() -> None:
    c = fresh_commander()
    assert c.handle_command(command(LAND), estimate_at(), 0).result == TEMPORARILY_REJECTED
    assert c.handle_command(command(RTL), estimate_at(), 0).result == TEMPORARILY_REJECTED


@pytest.mark.parametrize(
    ("main", "sub", "result", "mode_after"),
    [
        (4, 3, ACCEPTED, FlightMode.LOITER),  # already Hold: idempotent
        (4, 2, ACCEPTED, FlightMode.TAKEOFF),  # selectable while disarmed
        (4, 4, TEMPORARILY_REJECTED, FlightMode.LOITER),  # no mission stored
        (4, 5, TEMPORARILY_REJECTED, FlightMode.LOITER),  # Return needs an armed vehicle
        (6, 0, TEMPORARILY_REJECTED, FlightMode.LOITER),  # no offboard setpoints
        (3, 0, TEMPORARILY_REJECTED, FlightMode.LOITER),  # Position without sticks
        (7, 0, TEMPORARILY_REJECTED, FlightMode.LOITER),  # Stabilized without sticks
        (3, 1, TEMPORARILY_REJECTED, FlightMode.LOITER),  # Orbit only through DO_ORBIT
        (4, 7, DENIED, FlightMode.LOITER),  # no such auto mode
    ],
)
def test_set_mode_on_the_ground(main: int, sub: int, result: int, mode_after: FlightMode) -> None:
    c = fresh_commander()
    out = c.handle_command(command(SET_MODE, 1, main, sub), estimate_at(), 0)
    assert out.result == result
    assert c.mode is mode_after
    assert (out.text is None) == (result == ACCEPTED)


def test_set_mode_ignores_the_armed_flag_in_param1() -> None:
    c = fresh_commander()
    out = c.handle_command(command(SET_MODE, 1 | 128, 4, 2), estimate_at(), 0)
    assert out.result == ACCEPTED and c.mode is FlightMode.TAKEOFF and not c.armed


def test_mission_mode_selectable_while_disarmed_once_a_plan_exists() -> None:
    c = fresh_commander()
    lat, lon = round(PX4_SITL_HOME.lat_deg * 1e7), round(PX4_SITL_HOME.lon_deg * 1e7)
    c.on_mission_stored((MissionItem(0, 6, 16, 0, 1, 0, 0, 0, math.nan, lat, lon, 10.0),))
    out = c.handle_command(command(SET_MODE, 1, 4, 4), estimate_at(), 0)
    assert out.result == ACCEPTED and c.mode is FlightMode.MISSION and not c.armed
    assert c.custom_mode == 0x04040000
    assert c.mission_state == mavlink2.MISSION_STATE_NOT_STARTED


def test_offboard_accepted_only_with_fresh_setpoints() -> None:
    c = fresh_commander()
    est = estimate_at()
    msg = mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0b110111111000, 0.0, 0.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    c.on_vehicle_message(msg, est, 1_000_000)
    # COM_OF_LOSS_T = 1 s: fresh at 1.5 s, stale at 2.5 s
    assert c.handle_command(command(SET_MODE, 1, 6), est, 2_500_000).result == TEMPORARILY_REJECTED
    assert c.handle_command(command(SET_MODE, 1, 6), est, 1_500_000).result == ACCEPTED
    assert c.mode is FlightMode.OFFBOARD


@pytest.mark.parametrize("cmd", [2000, 2001, 2500, 2501, 206, 1000, 1001, 530, 203])
def test_camera_and_gimbal_commands_are_accepted(cmd: int) -> None:
    c = fresh_commander()
    assert c.handle_command(command(cmd), estimate_at(), 0).result == ACCEPTED
    assert c.payload_commands == 1


@pytest.mark.parametrize("cmd", [31000, 183, 511, 42006])
def test_unknown_commands_are_unsupported(cmd: int) -> None:
    c = fresh_commander()
    assert c.handle_command(command(cmd), estimate_at(), 0).result == UNSUPPORTED


def test_reboot_accepted_when_disarmed_and_denied_when_armed() -> None:
    c = fresh_commander()
    est = estimate_at()
    assert c.handle_command(command(246, 1), est, 0).result == ACCEPTED
    assert c.reboot_requested
    c2 = fresh_commander()
    c2.handle_command(command(ARM, 1), est, 0)
    assert c2.handle_command(command(246, 1), est, 0).result == DENIED
    assert c2.handle_command(command(246, 0), est, 0).result == ACCEPTED  # 0: do nothing


def test_set_home_current_and_given() -> None:
    c = fresh_commander()
    est = estimate_at(pos=(10.0, 20.0, -3.0))
    assert c.handle_command(command(179, 1), est, 0).result == ACCEPTED
    assert c.home_ned_m == (10.0, 20.0, -3.0)
    lat, lon, alt = PX4_SITL_HOME.to_geodetic(-30.0, 40.0, 0.0)
    req = command(179, 0, NAN, NAN, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5)
    assert c.handle_command(req, est, 0).result == ACCEPTED
    n, e, d = c.home_ned_m
    assert abs(n + 30.0) < 0.01 and abs(e - 40.0) < 0.01 and abs(d) < 1e-6
    assert abs(c.home_lat_deg - lat) < 1e-9 and abs(c.home_alt_m - alt) < 1e-6
    assert c.handle_command(command(179, 0), est, 0).result == DENIED  # no coordinates


def test_change_speed_validates_the_speed() -> None:
    c = fresh_commander()
    est = estimate_at()
    assert c.handle_command(command(178, 1, 8.0), est, 0).result == ACCEPTED
    assert c.mission.speed_m_s == 8.0
    assert c.handle_command(command(178, 1, -1.0), est, 0).result == ACCEPTED  # no change
    assert c.mission.speed_m_s == 8.0
    assert c.handle_command(command(178, 1, -2.0), est, 0).result == ACCEPTED  # default
    assert math.isnan(c.mission.speed_m_s)
    assert c.handle_command(command(178, 1, -5.0), est, 0).result == DENIED


def test_mission_start_without_a_plan_is_denied() -> None:
    c = fresh_commander()
    out = c.handle_command(command(300, 0, 0), estimate_at(), 0)
    assert out.result == DENIED and out.text == "Mission start denied: no valid mission"


def test_arming_in_return_mode_is_prevented() -> None:
    c = fresh_commander()
    est = estimate_at()
    c.mode = FlightMode.RTL  # e.g. left over; PX4 cannot arm in Return or Land
    out = c.handle_command(command(ARM, 1), est, 0)
    assert out.result == TEMPORARILY_REJECTED
    assert out.text == "Arming denied: Return mode prevents arming"


NAN = math.nan

"""Modes flown end to end on the kinematic double: takeoff, land, return, goto, orbit,
offboard, position control, and the auto-disarm timers."""

from __future__ import annotations

import itertools
import math

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.commander.commander import (
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
)
from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.commander_events import ACCEPTED, TEMPORARILY_REJECTED
from autopilot.msg.setpoint import ControlMode
from autopilot.navigation.flight_tasks import ReturnPhase

try:
    from tests.unit.test_commander_sim import Sim, command
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import Sim, command  # type: ignore[no-redef]

ARM, TAKEOFF, LAND, RTL, SET_MODE, REPOSITION, ORBIT = 400, 22, 21, 20, 176, 192, 34
NAN = math.nan


def airborne(alt_m: float = 10.0) -> Sim:
    """Armed and holding at ``alt_m`` above home, via a takeoff command."""
    sim = Sim()
    sim.params.set("MIS_TAKEOFF_ALT", alt_m)
    assert sim.do(command(ARM, 1)) == ACCEPTED
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    sim.run(60, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    sim.run(3)
    return sim


def test_takeoff_climbs_to_mis_takeoff_alt_then_holds() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    assert sim.cmdr.mode is FlightMode.TAKEOFF
    states: set[int] = set()

    def watch(s: Sim) -> bool:
        states.add(s.cmdr.landed_state)
        return s.cmdr.mode is FlightMode.LOITER

    t = sim.run(30, until=watch)
    assert LANDED_TAKEOFF in states
    # 2.5 m at MPC_TKO_SPEED 1.5 m/s with a 2 m/s^2 ramp: about 1.7 s + 0.75 s, plus settling
    assert 2.0 < t < 6.0
    sim.run(5)
    assert abs(sim.alt_m - 2.5) < 0.1
    assert sim.cmdr.landed_state == LANDED_IN_AIR
    assert math.hypot(sim.vehicle.pos[0], sim.vehicle.pos[1]) < 0.05  # straight up


def test_takeoff_climb_rate_is_mpc_tko_speed() -> None:
    sim = Sim()
    sim.params.set("MIS_TAKEOFF_ALT", 20.0)
    sim.do(command(ARM, 1))
    sim.do(command(TAKEOFF))
    sim.run(5)
    climb = -sim.vehicle.vel[2]
    assert abs(climb - sim.params.get("MPC_TKO_SPEED")) < 0.05  # 1.5 m/s mid-climb


def test_takeoff_to_an_amsl_altitude_given_in_param7() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    target_amsl = sim.origin.alt_m + 6.0  # home is at the origin's altitude
    sim.do(command(TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, target_amsl))
    sim.run(40, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    sim.run(3)
    assert abs(sim.alt_m - 6.0) < 0.1


def test_takeoff_resend_does_not_restart_the_climb() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    sim.do(command(TAKEOFF))
    sim.run(1.0)
    sp_before = sim.sp.pos_ned_m[2]
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    sim.tick()
    assert sim.sp.pos_ned_m[2] <= sp_before  # target kept rising, not reset to the vehicle


def test_land_then_auto_disarm_after_com_disarm_land() -> None:
    sim = airborne(5.0)
    assert sim.do(command(LAND)) == ACCEPTED
    assert sim.cmdr.landed_state == LANDED_LANDING
    sim.run(30, until=lambda s: s.cmdr.landed)
    landed_us = sim.now_us
    assert sim.alt_m == 0.0 and sim.cmdr.landed_state == LANDED_ON_GROUND
    assert "Landing detected" in sim.texts
    sim.run(5, until=lambda s: not s.cmdr.armed)
    # COM_DISARM_LAND = 2 s after the land detector said landed (one tick of slack)
    assert abs((sim.now_us - landed_us) * 1e-6 - 2.0) <= 0.021
    assert "Disarmed by landing" in sim.texts
    assert sim.cmdr.mode is FlightMode.LOITER  # PX4 leaves Land on disarm
    assert sim.sp.mode is ControlMode.IDLE


def test_land_descends_at_mpc_land_speed_near_the_ground() -> None:
    sim = airborne(4.0)
    sim.do(command(LAND))
    sim.run(3)  # below MPC_LAND_ALT2 = 5 m the whole way
    assert abs(sim.vehicle.vel[2] - sim.params.get("MPC_LAND_SPEED")) < 0.05


def test_preflight_auto_disarm_without_takeoff() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    armed_us = sim.now_us
    sim.run(15, until=lambda s: not s.cmdr.armed)
    # COM_DISARM_PRFLT = 10 s
    assert abs((sim.now_us - armed_us) * 1e-6 - 10.0) <= 0.021
    assert "Disarmed by auto preflight disarming" in sim.texts


def test_return_climbs_flies_home_descends_and_lands() -> None:
    sim = airborne(5.0)
    p = sim.params
    p.set("RTL_RETURN_ALT", 15.0)
    p.set("RTL_DESCEND_ALT", 8.0)
    p.set("RTL_LAND_DELAY", 2.0)
    lat, lon, alt = sim.origin.to_geodetic(40.0, 30.0, -5.0)
    sim.do(command(REPOSITION, -1, 1, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5))
    sim.run(60, until=lambda s: math.dist(s.vehicle.pos, (40.0, 30.0, -5.0)) < 0.3)
    assert sim.do(command(RTL)) == ACCEPTED
    phases: list[ReturnPhase] = []
    max_alt = 0.0

    def watch(s: Sim) -> bool:
        nonlocal max_alt
        rtl = s.cmdr._rtl
        if rtl is not None and (not phases or phases[-1] is not rtl.phase):
            phases.append(rtl.phase)
        max_alt = max(max_alt, s.alt_m)
        return not s.cmdr.armed

    sim.run(120, until=watch)
    assert [ph.name for ph in phases] == ["CLIMB", "RETURN", "DESCEND", "LOITER", "LAND", "LANDED"]
    assert abs(max_alt - 15.0) < 0.3  # climbed to RTL_RETURN_ALT, not higher
    assert math.hypot(sim.vehicle.pos[0], sim.vehicle.pos[1]) < 0.3  # landed at home
    assert not sim.cmdr.armed and "Disarmed by landing" in sim.texts


def test_return_from_above_return_alt_keeps_altitude() -> None:
    sim = airborne(25.0)
    sim.params.set("RTL_RETURN_ALT", 15.0)
    lat, lon, alt = sim.origin.to_geodetic(30.0, 0.0, -25.0)
    sim.do(command(REPOSITION, -1, 1, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5))
    sim.run(60, until=lambda s: math.dist(s.vehicle.pos, (30.0, 0.0, -25.0)) < 0.3)
    sim.do(command(RTL))
    max_alt = 0.0

    def watch(s: Sim) -> bool:
        nonlocal max_alt
        max_alt = max(max_alt, s.alt_m)
        rtl = s.cmdr._rtl
        return rtl is not None and rtl.phase.name == "DESCEND"

    sim.run(60, until=watch)
    assert max_alt < 25.3  # returned at 25 m: already above RTL_RETURN_ALT


def test_reposition_flies_there_and_holds() -> None:
    sim = airborne(10.0)
    lat, lon, _ = sim.origin.to_geodetic(30.0, -40.0, 0.0)
    # frame 6: altitude 15 m above home; yaw 90 deg
    req = command(REPOSITION, -1, 1, 0, math.pi / 2, lat * 1e7, lon * 1e7, 15.0,
                  is_int=True, frame=6)  # fmt: skip
    assert sim.do(req) == ACCEPTED
    assert sim.cmdr.mode is FlightMode.LOITER
    sim.run(40)
    assert math.dist(sim.vehicle.pos, (30.0, -40.0, -15.0)) < 0.1
    assert abs(sim.vehicle.yaw - math.pi / 2) < 0.01


def test_reposition_speed_param_limits_the_ground_speed() -> None:
    sim = airborne(10.0)
    lat, lon, alt = sim.origin.to_geodetic(100.0, 0.0, -10.0)
    sim.do(command(REPOSITION, 2.0, 1, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5))
    sim.run(10)
    assert abs(sim.vehicle.vel[0] - 2.0) < 0.05


def test_orbit_circles_at_the_radius() -> None:
    sim = airborne(10.0)
    lat, lon, alt = sim.origin.to_geodetic(20.0, 0.0, -10.0)
    # radius 15 m clockwise, 3 m/s, front to centre
    req = command(ORBIT, 15.0, 3.0, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5)
    assert sim.do(req) == ACCEPTED
    assert sim.cmdr.mode is FlightMode.ORBIT
    assert sim.cmdr.custom_mode == 0x01030000
    sim.run(20)  # approach and spin up
    radii = []
    angles = []
    for _ in range(500):  # 10 s
        sim.tick()
        dn, de = sim.vehicle.pos[0] - 20.0, sim.vehicle.pos[1]
        radii.append(math.hypot(dn, de))
        angles.append(math.atan2(de, dn))
    assert max(abs(r - 15.0) for r in radii) < 0.3
    swept = sum(math.remainder(b - a, 2 * math.pi) for a, b in itertools.pairwise(angles))
    # 3 m/s on r = 15 m: 0.2 rad/s for 10 s = 2 rad, positive = clockwise seen from above
    assert abs(swept - 2.0) < 0.05
    assert abs(sim.alt_m - 10.0) < 0.1


def test_orbit_altitude_is_amsl_even_in_the_relative_frame_mavsdk_sends() -> None:
    # MAVSDK's do_orbit leaves COMMAND_INT.frame at GLOBAL_RELATIVE_ALT (3) and puts the AMSL
    # altitude in z; PX4 reads z as AMSL whatever the frame. Read as relative, z = home + 12
    # would send the vehicle about 500 m up.
    sim = airborne(10.0)
    lat, lon, _ = sim.origin.to_geodetic(20.0, 0.0, 0.0)
    z_amsl = sim.origin.alt_m + 12.0  # home is at the origin's altitude: 12 m above home
    req = command(ORBIT, 10.0, 2.0, 0, NAN, lat * 1e7, lon * 1e7, z_amsl, is_int=True, frame=3)
    assert sim.do(req) == ACCEPTED
    sim.run(25)
    assert abs(sim.alt_m - 12.0) < 0.1
    assert abs(math.hypot(sim.vehicle.pos[0] - 20.0, sim.vehicle.pos[1]) - 10.0) < 0.3


def test_orbit_rejected_on_the_ground() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    assert sim.do(command(ORBIT, 10.0, 2.0)) == TEMPORARILY_REJECTED


def offboard_velocity_body(fwd: float, right: float, down: float) -> mavlink2.MAVLink_message:
    mask = 0b0000_1101_1100_0111  # ignore position, acceleration, yaw; use yaw rate
    return mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 8, mask, 0, 0, 0, fwd, right, down, 0, 0, 0, 0, 0.0
    )


def test_offboard_body_velocity_is_rotated_by_yaw_and_loss_falls_back_to_hold() -> None:
    sim = airborne(10.0)
    sim.vehicle.yaw = math.pi / 2  # facing east
    for _ in range(5):
        sim.send(offboard_velocity_body(2.0, 0.0, 0.0))
        sim.tick()
    assert sim.do(command(SET_MODE, 1, 6)) == ACCEPTED
    for _ in range(150):  # 3 s streaming at 50 Hz
        sim.send(offboard_velocity_body(2.0, 0.0, 0.0))
        sim.tick()
    assert sim.sp.mode is ControlMode.VELOCITY
    assert abs(sim.vehicle.vel[1] - 2.0) < 0.05 and abs(sim.vehicle.vel[0]) < 0.05  # east
    stop_us = sim.now_us
    sim.run(3, until=lambda s: s.cmdr.mode is not FlightMode.OFFBOARD)
    # COM_OF_LOSS_T = 1 s, COM_OBL_RC_ACT = 0 (Position) without sticks -> Hold
    assert abs((sim.now_us - stop_us) * 1e-6 - 1.0) < 0.05
    assert sim.cmdr.mode is FlightMode.LOITER
    assert any(t.startswith("Failsafe: offboard lost") for t in sim.texts)
    sim.run(5)
    assert math.hypot(*sim.vehicle.vel[:2]) < 0.05  # stopped and holding


def test_offboard_loss_action_land() -> None:
    sim = airborne(10.0)
    sim.params.set("COM_OBL_RC_ACT", 4)
    sim.send(offboard_velocity_body(0.0, 0.0, 0.0))
    sim.do(command(SET_MODE, 1, 6))
    sim.run(2)
    assert sim.cmdr.mode is FlightMode.LAND


def test_offboard_position_local_ned_from_the_ground() -> None:
    sim = Sim()
    target = mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0b1111_1111_1000, 5.0, -3.0, -4.0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    sim.send(target)
    assert sim.do(command(SET_MODE, 1, 6)) == ACCEPTED
    assert sim.do(command(ARM, 1)) == ACCEPTED
    for _ in range(500):  # 10 s
        sim.send(target)
        sim.tick()
    assert math.dist(sim.vehicle.pos, (5.0, -3.0, -4.0)) < 0.01


def test_offboard_global_relative_alt() -> None:
    sim = airborne(5.0)
    lat, lon, _ = sim.origin.to_geodetic(12.0, 7.0, 0.0)
    msg = mavlink2.MAVLink_set_position_target_global_int_message(
        0, 1, 1, 6, 0b1111_1111_1000, round(lat * 1e7), round(lon * 1e7), 9.0,
        0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    sim.send(msg)
    sim.do(command(SET_MODE, 1, 6))
    for _ in range(750):
        sim.send(msg)
        sim.tick()
    assert math.dist(sim.vehicle.pos, (12.0, 7.0, -9.0)) < 0.05  # degE7 rounding ~ 1 cm


def manual(x: int, y: int, z: int, r: int) -> mavlink2.MAVLink_message:
    return mavlink2.MAVLink_manual_control_message(1, x, y, z, r, 0)


def test_position_mode_sticks_fly_velocity_and_centred_sticks_hold() -> None:
    sim = airborne(10.0)
    sim.send(manual(0, 0, 500, 0))
    assert sim.do(command(SET_MODE, 1, 3)) == ACCEPTED
    for _ in range(150):  # half forward stick: 0.5 * MPC_VEL_MANUAL 10 = 5 m/s north
        sim.send(manual(500, 0, 500, 0))
        sim.tick()
    assert abs(sim.vehicle.vel[0] - 5.0) < 0.05
    for _ in range(300):
        sim.send(manual(0, 0, 500, 0))
        sim.tick()
    held = tuple(sim.vehicle.pos)
    for _ in range(100):
        sim.send(manual(0, 0, 500, 0))
        sim.tick()
    assert math.dist(held, sim.vehicle.pos) < 0.01
    assert abs(sim.alt_m - 10.0) < 0.2


def test_manual_control_loss_in_position_mode_triggers_return() -> None:
    sim = airborne(10.0)
    sim.send(manual(0, 0, 500, 0))
    sim.do(command(SET_MODE, 1, 3))
    sim.run(1.0)  # COM_RC_LOSS_T = 0.5 s, NAV_RCL_ACT = 2 (Return)
    assert sim.cmdr.mode is FlightMode.RTL
    assert "Failsafe: manual control lost, returning" in sim.texts


def test_hold_request_while_repositioning_is_idempotent() -> None:
    sim = airborne(10.0)
    lat, lon, alt = sim.origin.to_geodetic(200.0, 0.0, -10.0)
    sim.do(command(REPOSITION, -1, 1, 0, NAN, lat * 1e7, lon * 1e7, alt, is_int=True, frame=5))
    sim.run(10)
    x0 = sim.vehicle.pos[0]
    assert sim.do(command(SET_MODE, 1, 4, 3)) == ACCEPTED  # Hold while in Hold: no restart
    sim.run(1)
    assert sim.vehicle.pos[0] - x0 > 4.9  # still cruising at 5 m/s towards the target


def test_hold_entered_in_flight_brakes_to_a_stop() -> None:
    sim = airborne(10.0)
    for _ in range(5):
        sim.send(offboard_velocity_body(5.0, 0.0, 0.0))
        sim.tick()
    sim.do(command(SET_MODE, 1, 6))
    for _ in range(200):
        sim.send(offboard_velocity_body(5.0, 0.0, 0.0))
        sim.tick()
    x0 = sim.vehicle.pos[0]
    assert sim.do(command(SET_MODE, 1, 4, 3)) == ACCEPTED
    sim.run(8)
    # stopping distance v^2 / (2 MPC_ACC_HOR) = 25 / 6 = 4.2 m ahead of where Hold began
    assert abs(sim.vehicle.pos[0] - x0 - 25.0 / 6.0) < 0.1
    assert abs(sim.vehicle.vel[0]) < 0.02


def test_position_lost_in_hold_lands() -> None:
    sim = airborne(10.0)
    sim.flags["global_position_valid"] = False
    sim.tick()
    assert sim.cmdr.mode is FlightMode.LAND
    assert "Failsafe: no global position, landing" in sim.texts


def test_reposition_from_the_ground_climbs_first() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    lat, lon, _ = sim.origin.to_geodetic(20.0, 0.0, 0.0)
    req = command(REPOSITION, -1, 1, 0, NAN, lat * 1e7, lon * 1e7, 8.0, is_int=True, frame=6)
    assert sim.do(req) == ACCEPTED
    sim.run(40)
    assert math.dist(sim.vehicle.pos, (20.0, 0.0, -8.0)) < 0.05
    low = [p for (_, p, _) in sim.track if 0.0 > p[2] > -2.0]  # below MIS_TAKEOFF_ALT 2.5 m
    assert low and max(abs(p[0]) for p in low) < 0.05  # vertical until clear of the ground


def test_offboard_attitude_target_maps_to_attitude_setpoint() -> None:
    sim = airborne(10.0)
    q = (0.9659258, 0.0, 0.0, 0.258819)  # 30 deg yaw
    msg = mavlink2.MAVLink_set_attitude_target_message(0, 1, 1, 0b0000_0111, q, 0, 0, 0, 0.5)
    sim.send(msg)
    assert sim.do(command(SET_MODE, 1, 6)) == ACCEPTED
    sim.send(msg)
    sim.tick()
    assert sim.sp.mode is ControlMode.ATTITUDE
    assert sim.sp.thrust == 0.5
    assert abs(sim.sp.quat_wxyz[3] - 0.258819) < 1e-6
    rates = mavlink2.MAVLink_set_attitude_target_message(
        0, 1, 1, 0b1000_0000, (1.0, 0.0, 0.0, 0.0), 0.1, -0.2, 0.3, 0.6
    )
    sim.send(rates)
    sim.tick()
    assert sim.sp.mode is ControlMode.RATES
    assert sim.sp.rates_body_rad_s == (0.1, -0.2, 0.3) and sim.sp.thrust == 0.6


def test_stabilized_sticks_map_to_tilt_and_thrust() -> None:
    sim = airborne(10.0)
    sim.send(manual(0, 0, 500, 0))
    assert sim.do(command(SET_MODE, 1, 7)) == ACCEPTED
    sim.send(manual(1000, -500, 500, 0))  # full forward, half left
    sim.tick()
    sp = sim.sp
    assert sp.mode is ControlMode.ATTITUDE and sp.thrust == 0.5
    w, x, y, z = sp.quat_wxyz
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))
    # MPC_MAN_TILT_MAX 35 deg: pitch -35 deg (nose down), roll -17.5 deg (left)
    assert abs(math.degrees(pitch) + 35.0) < 1e-6
    assert abs(math.degrees(roll) + 17.5) < 1e-6


def test_arming_in_position_mode_refuses_throttle_above_centre() -> None:
    sim = Sim()
    sim.send(manual(0, 0, 500, 0))
    assert sim.do(command(SET_MODE, 1, 3)) == ACCEPTED
    sim.send(manual(0, 0, 900, 0))
    assert sim.do(command(ARM, 1)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Arming denied: throttle above center"
    sim.send(manual(0, 0, 500, 0))
    assert sim.do(command(ARM, 1)) == ACCEPTED

"""Missions flown through the commander on the kinematic double."""

from __future__ import annotations

import math

from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.commander_events import ACCEPTED, TEMPORARILY_REJECTED
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_executor import ACTIVE, COMPLETE, NOT_STARTED, PAUSED

try:
    from tests.unit.test_commander_sim import Sim, command
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import Sim, command  # type: ignore[no-redef]

ARM, SET_MODE = 400, 176
NAN = math.nan
WP, TAKEOFF, LAND, RTL, DELAY, LOITER_TIME, JUMP, SPEED = 16, 22, 21, 20, 93, 19, 177, 178


def item(
    seq: int,
    cmd: int,
    n: float = 0.0,
    e: float = 0.0,
    alt: float = 10.0,
    p1: float = 0.0,
    p2: float = 0.0,
    p4: float = NAN,
    frame: int = 6,
) -> MissionItem:
    """A MISSION_ITEM_INT at (n, e) metres from home, ``alt`` above home (frame 6)."""
    lat, lon, _ = PX4_SITL_HOME.to_geodetic(n, e, 0.0)
    x, y = (round(lat * 1e7), round(lon * 1e7)) if (n, e) != (0.0, 0.0) else (0, 0)
    if cmd in (WP, LOITER_TIME) and (n, e) == (0.0, 0.0):
        x, y = round(lat * 1e7), round(lon * 1e7)
    if cmd not in (WP, TAKEOFF, LAND, LOITER_TIME):
        frame, x, y, alt = 2, 0, 0, 0.0
    return MissionItem(seq, frame, cmd, 0, 1, p1, p2, 0.0, p4, x, y, alt)


def start(sim: Sim, items: tuple[MissionItem, ...]) -> None:
    sim.cmdr.on_mission_stored(items)
    assert sim.do(command(SET_MODE, 1, 4, 4)) == ACCEPTED
    assert sim.do(command(ARM, 1)) == ACCEPTED


def square() -> tuple[MissionItem, ...]:
    return (
        item(0, WP, 0.0, 0.0, 10.0),
        item(1, WP, 60.0, 0.0, 10.0),
        item(2, WP, 60.0, 60.0, 10.0),
        item(3, WP, 0.0, 60.0, 10.0),
    )


def test_mission_from_the_ground_takes_off_then_visits_waypoints_in_order() -> None:
    sim = Sim()
    start(sim, square())
    assert sim.cmdr.mission_state == ACTIVE
    assert sim.cmdr.landed_state in (1, 3)  # on the ground or taking off, not yet in air
    order: list[int] = []
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    order = sim.reached
    assert order == [0, 1, 2, 3]
    assert sim.cmdr.mission_state == COMPLETE
    assert sim.cmdr.mission_seq_current == 3
    assert "Mission finished" in sim.texts
    # took off vertically: no horizontal motion below 9 m
    low = [p for (_, p, _) in sim.track if -p[2] < 9.0 and p[2] < 0.0]
    assert low and max(math.hypot(p[0], p[1]) for p in low) < 0.05
    # holds at the last waypoint afterwards, like PX4
    sim.run(10)
    assert math.dist(sim.vehicle.pos, (0.0, 60.0, -10.0)) < 0.05
    assert sim.cmdr.armed and sim.cmdr.mode is FlightMode.MISSION


def test_implicit_takeoff_goes_to_mis_takeoff_alt_when_higher_than_the_first_waypoint() -> None:
    sim = Sim()
    sim.params.set("MIS_TAKEOFF_ALT", 8.0)
    start(sim, (item(0, WP, 30.0, 0.0, 3.0),))
    top = 0.0
    while sim.cmdr.mission.stage.name == "TAKEOFF":
        sim.tick()
        top = max(top, sim.alt_m)
    assert abs(top - 8.0) < 0.8  # climbed to max(3 m, MIS_TAKEOFF_ALT 8 m) first


def test_straight_leg_cross_track_error_below_one_metre_at_cruise() -> None:
    sim = Sim()
    items = (item(0, WP, 0.0, 0.0, 10.0), item(1, WP, 80.0, 60.0, 10.0))  # 100 m diagonal
    start(sim, items)
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    worst = 0.0
    speeds = []
    for _, p, sp in sim.track:
        along = p[0] * 0.8 + p[1] * 0.6
        if 10.0 < along < 90.0:
            worst = max(worst, abs(p[0] * 0.6 - p[1] * 0.8))  # distance from the line
            speeds.append(math.hypot(sp.vel_ned_m_s[0], sp.vel_ned_m_s[1]))
    assert worst < 1.0
    assert abs(max(speeds) - 5.0) < 1e-6  # MPC_XY_CRUISE feedforward along the leg


def test_stopping_waypoint_is_approached_without_overshoot() -> None:
    sim = Sim()
    start(sim, (item(0, WP, 0.0, 0.0, 10.0), item(1, WP, 50.0, 0.0, 10.0)))
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    sim.run(5)
    assert max(p[0] for (_, p, _) in sim.track) < 50.05


def test_do_change_speed_item_sets_the_cruise_speed() -> None:
    sim = Sim()
    items = (item(0, WP, 0.0, 0.0, 10.0), item(1, SPEED, p1=1, p2=8.0), item(2, WP, 150.0, 0.0))
    start(sim, items)
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 2]
    speeds = [math.hypot(sp.vel_ned_m_s[0], sp.vel_ned_m_s[1]) for (_, _, sp) in sim.track]
    assert abs(max(v for v in speeds if not math.isnan(v)) - 8.0) < 1e-6


def test_do_jump_repeats_the_block() -> None:
    sim = Sim()
    items = (
        item(0, WP, 0.0, 0.0, 10.0),
        item(1, WP, 10.0, 0.0, 10.0),
        item(2, JUMP, p1=0, p2=2),  # jump back to 0 twice: the block runs three times
        item(3, WP, 0.0, 0.0, 10.0),
    )
    start(sim, items)
    sim.run(300, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 0, 1, 0, 1, 3]


def test_delay_and_loiter_time_wait_the_given_time() -> None:
    sim = Sim()
    items = (
        item(0, WP, 0.0, 0.0, 10.0),
        item(1, DELAY, p1=4.0),
        item(2, LOITER_TIME, 20.0, 0.0, 10.0, p1=3.0),
        item(3, WP, 20.0, 20.0, 10.0, p1=2.0),  # hold 2 s at the waypoint
    )
    start(sim, items)
    times: dict[int, int] = {}

    def watch(s: Sim) -> bool:
        for seq in s.reached:
            times.setdefault(seq, s.now_us)
        return s.cmdr.mission_state == COMPLETE

    sim.run(120, until=watch)
    assert sim.reached == [0, 1, 2, 3]
    assert abs((times[1] - times[0]) * 1e-6 - 4.0) <= 0.021  # NAV_DELAY 4 s after item 0
    # loiter 3 s after arriving at item 2; waypoint hold 2 s after arriving at item 3
    arrive2 = next(t for (t, p, _) in sim.track if t > times[1] and math.dist(p, (20, 0, -10)) < 2)
    assert 3.0 <= (times[2] - arrive2) * 1e-6 <= 3.1
    arrive3 = next(t for (t, p, _) in sim.track if t > times[2] and math.dist(p, (20, 20, -10)) < 2)
    assert 2.0 <= (times[3] - arrive3) * 1e-6 <= 2.1


def test_mission_ending_in_land_lands_and_disarms() -> None:
    sim = Sim()
    items = (item(0, TAKEOFF, alt=6.0), item(1, WP, 20.0, 0.0, 6.0), item(2, LAND, 20.0, 10.0))
    start(sim, items)
    sim.run(120, until=lambda s: not s.cmdr.armed)
    assert sim.reached == [0, 1, 2]
    assert sim.cmdr.mission_state == COMPLETE
    assert math.dist(sim.vehicle.pos, (20.0, 10.0, 0.0)) < 0.3
    assert "Disarmed by landing" in sim.texts


def test_mission_ending_in_return_lands_at_home() -> None:
    sim = Sim()
    sim.params.set("RTL_RETURN_ALT", 12.0)
    sim.params.set("RTL_DESCEND_ALT", 6.0)
    start(sim, (item(0, WP, 40.0, 0.0, 10.0), item(1, RTL)))
    sim.run(200, until=lambda s: not s.cmdr.armed)
    assert sim.reached == [0, 1]
    assert math.hypot(sim.vehicle.pos[0], sim.vehicle.pos[1]) < 0.3


def test_pause_and_resume_continue_from_the_current_item() -> None:
    sim = Sim()
    start(sim, square())
    sim.run(120, until=lambda s: s.reached == [0, 1])
    sim.run(3)
    assert sim.do(command(193, 0)) == ACCEPTED  # pause: Hold
    assert sim.cmdr.mode is FlightMode.LOITER and sim.cmdr.mission_state == PAUSED
    sim.run(6)
    held = tuple(sim.vehicle.pos)
    sim.run(2)
    assert math.dist(held, sim.vehicle.pos) < 0.01
    assert sim.do(command(193, 1)) == ACCEPTED  # continue
    assert sim.cmdr.mission_state == ACTIVE and sim.cmdr.mission_seq_current == 2
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 2, 3]


def test_set_current_skips_ahead() -> None:
    sim = Sim()
    start(sim, square())
    sim.run(120, until=lambda s: s.reached == [0])
    sim.cmdr.on_mission_set_current(3)
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 3]


def test_new_upload_while_flying_restarts_with_the_new_plan() -> None:
    sim = Sim()
    start(sim, square())
    sim.run(120, until=lambda s: s.reached == [0, 1])
    old_id = sim.cmdr.mission_id
    sim.cmdr.on_mission_stored((item(0, WP, 0.0, 0.0, 10.0),))
    assert sim.cmdr.mission_id != old_id and sim.cmdr.mission_total == 1
    assert sim.cmdr.mission_state == ACTIVE
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 0]
    sim.run(5)
    assert math.dist(sim.vehicle.pos, (0.0, 0.0, -10.0)) < 0.05


def test_clearing_the_mission_in_flight_holds() -> None:
    sim = Sim()
    start(sim, square())
    sim.run(120, until=lambda s: s.reached == [0])
    sim.cmdr.on_mission_cleared()
    assert sim.cmdr.mode is FlightMode.LOITER
    assert sim.cmdr.mission_state == 1  # NO_MISSION
    assert sim.cmdr.mission_id == 0


def test_mission_start_command_arms_and_flies() -> None:
    sim = Sim()
    sim.cmdr.on_mission_stored(square())
    assert sim.cmdr.mission_state == NOT_STARTED
    assert sim.do(command(300, 0, 3)) == ACCEPTED
    assert sim.cmdr.armed and sim.cmdr.mode is FlightMode.MISSION
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 2, 3]


def test_mission_start_refused_when_the_first_waypoint_is_too_far() -> None:
    sim = Sim()
    sim.cmdr.on_mission_stored((item(0, WP, 2000.0, 0.0, 10.0),))  # MIS_DIST_1WP = 900 m
    sim.do(command(SET_MODE, 1, 4, 4))
    assert sim.do(command(ARM, 1)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Arming denied: first waypoint too far away (2000 m)"


def test_restart_after_completion_flies_again_from_the_first_item() -> None:
    sim = Sim()
    start(sim, square()[:2])
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    sim.do(command(SET_MODE, 1, 4, 3))
    sim.do(command(SET_MODE, 1, 4, 4))
    assert sim.cmdr.mission_state == ACTIVE and sim.cmdr.mission_seq_current == 0
    sim.run(120, until=lambda s: s.cmdr.mission_state == COMPLETE)
    assert sim.reached == [0, 1, 0, 1]

"""4-D timed missions: arrival times encoded in DO_CHANGE_SPEED and met in flight."""

from __future__ import annotations

import math
import re

import pytest

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.mission_item import MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.mission_validation import validate_item, validate_plan
from autopilot.navigation.timed_mission import (
    TimedMissionError,
    TimedWaypoint,
    leg_times_s,
    timed_mission_items,
)
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.world import load_scenario

NAN = math.nan
# five legs at 20 m: 4 m/s, 3 m/s, 6 m/s, 2.5 m/s and 5 m/s mean speeds
FIVE_LEGS = (
    TimedWaypoint(60.0, 0.0, 20.0, 15.0),  # 60 m in 15 s
    TimedWaypoint(60.0, 60.0, 20.0, 35.0),  # 60 m in 20 s
    TimedWaypoint(0.0, 60.0, 20.0, 45.0),  # 60 m in 10 s
    TimedWaypoint(0.0, 20.0, 20.0, 61.0),  # 40 m in 16 s
    TimedWaypoint(40.0, 20.0, 20.0, 69.0),  # 40 m in 8 s
)


def test_items_carry_mean_speed_and_leg_time() -> None:
    items = timed_mission_items(PX4_SITL_HOME, FIVE_LEGS, 20.0)
    # takeoff, 5 x (speed, waypoint), RTL
    assert [it.command for it in items] == [22] + [178, 16] * 5 + [20]
    speed = items[1]
    assert (speed.param1, speed.param2, speed.param3, speed.param4) == (1.0, 4.0, -1.0, 15.0)
    assert items[5].param2 == 6.0 and items[5].param4 == 10.0  # 60 m / 10 s
    assert leg_times_s(items) == [(2, 15.0), (4, 20.0), (6, 10.0), (8, 16.0), (10, 8.0)]
    assert all(validate_item(it) == 0 for it in items)
    assert validate_plan(MISSION_TYPE_MISSION, items) == (0, "")


def test_times_must_increase_and_be_flyable() -> None:
    with pytest.raises(TimedMissionError, match="waypoint 2: arrival 10 s is not after 15 s"):
        timed_mission_items(
            PX4_SITL_HOME, (FIVE_LEGS[0], TimedWaypoint(0.0, 0.0, 20.0, 10.0)), 20.0
        )
    with pytest.raises(TimedMissionError, match=r"needs 30.0 m/s \(max 12\)"):
        timed_mission_items(PX4_SITL_HOME, (TimedWaypoint(60.0, 0.0, 20.0, 2.0),), 20.0)


def fly(items: tuple[MissionItem, ...], seconds: float, texts: list[str] | None = None) -> Vehicle:
    v = Vehicle(VehicleConfig(scenario=load_scenario("sim/scenarios/open_field.toml")))
    if texts is not None:  # every STATUSTEXT the vehicle broadcasts
        v.text_listeners.append(lambda severity, text: texts.append(text))
    v.missions.replace(MISSION_TYPE_MISSION, items)
    v.commander.on_mission_stored(items)
    v.run_for(1.0)
    v._command_self(400, (1.0, 0.0), v.estimate, v.now_us)
    v._command_self(176, (1.0, 4.0, 4.0), v.estimate, v.now_us)  # AUTO.MISSION
    v.run_for(seconds)
    return v


def test_five_timed_legs_arrive_within_1_s_in_calm_air() -> None:
    items = timed_mission_items(PX4_SITL_HOME, FIVE_LEGS, 20.0, rtl=False)
    v = fly(items, 100.0)
    log = v.commander.mission.timing_log
    assert [seq for seq, _, _ in log] == [2, 4, 6, 8, 10]
    t0 = log[0][1] - 15.0  # the schedule starts when the first timed leg starts
    for (_, sched_s, actual_s), wp in zip(log, FIVE_LEGS, strict=True):
        assert sched_s - t0 == pytest.approx(wp.arrival_s, abs=1e-6)
        # measured: within 0.04 s of the schedule on every leg (seed 0)
        assert abs(actual_s - sched_s) < 0.5, log


def test_an_impossible_leg_is_announced_and_flown_at_max_speed() -> None:
    # 150 m in 9 s: DO_CHANGE_SPEED caps at 50 m/s (validation); the vehicle's 12 m/s
    # MPC_XY_VEL_MAX needs 150/12 + 12/3 = 16.5 s rest to rest
    items = timed_mission_items(
        PX4_SITL_HOME, (TimedWaypoint(150.0, 0.0, 20.0, 9.0),), 20.0, rtl=False,
        max_speed_m_s=50.0,
    )  # fmt: skip
    texts: list[str] = []
    v = fly(items, 40.0, texts)
    # (the leg starts where the takeoff ended, a few cm off: 16.5 or 16.6 s)
    assert any(re.match(r"Mission: item 2 needs 16\.[56] s, 9\.0 s left", s) for s in texts), texts
    assert any(re.match(r"Mission: item 2 \d+\.\d s late", s) for s in texts), texts
    ((_, sched_s, actual_s),) = v.commander.mission.timing_log
    assert actual_s - sched_s > 5.0

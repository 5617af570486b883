"""Missions and straight paths against the navigation map's obstacles (fence_check.py):
a path below a top is refused naming the item and the obstacle, above it (with the
clearance) it is accepted, and the mission manager flies it round with PLN_REROUTE = 1."""

from __future__ import annotations

from autopilot.commander import params as commander_params
from autopilot.lib.obstacle_field import Obstacle
from autopilot.navigation import fence_check, geofence, mission_params, planner_params
from autopilot.navigation.fence_check import (
    DENIED,
    KIND_LEG,
    KIND_POINT,
    OBSTACLE_CLEARANCE_M,
    check_mission,
    map_obstacles,
    obstacle_zones_for,
    path_through_obstacle,
)
from autopilot.navigation.mission_manager import FlyMission, MissionManager
from autopilot.params.registry import ParamStore
from tests.unit.test_fence_check import ORIGIN, RTL, item

TOWER = Obstacle(
    "tower", "building", ((40.0, -70.0), (40.0, -40.0), (70.0, -40.0), (70.0, -70.0)), 40.0
)
OBSTACLES = map_obstacles((TOWER,), lambda n, e: 0.0)
BEYOND = (110.0, -110.0)  # home -> here runs through the tower's middle


def params() -> ParamStore:
    return ParamStore(
        mission_params.PARAMS + geofence.PARAMS + fence_check.PARAMS + planner_params.PARAMS
    )


def params_with_rtl() -> ParamStore:
    return ParamStore(
        mission_params.PARAMS + geofence.PARAMS + fence_check.PARAMS + commander_params.PARAMS
    )


def check(items: tuple, p: ParamStore | None = None) -> fence_check.FenceCheckResult:  # type: ignore[type-arg]
    return check_mission(items, (), ORIGIN, (0.0, 0.0), p or params(), 0.0, OBSTACLES)


def test_a_leg_through_the_tower_below_its_top_is_refused_naming_item_and_building() -> None:
    r = check((item(0, *BEYOND, z=20.0),))
    assert r.result == DENIED
    assert (
        r.text == "Mission item 0: leg from home passes through building 'tower' (top 40 m) at 20 m"
    )
    assert [(b.kind, b.zone) for b in r.blocked_legs] == [(KIND_LEG, "building 'tower'")]


def test_the_height_along_a_climbing_leg_decides_where_it_meets_the_footprint() -> None:
    # item 0 beside home at 10 m, item 1 beyond the tower: the leg (155 m) reaches the
    # footprint grown by the 1 m berth after ~55 m, i.e. at a fraction ~0.35 of its climb
    climbs_to_150 = (item(0, 0.0, 0.0, z=10.0), item(1, *BEYOND, z=150.0))
    assert check(climbs_to_150).accepted  # ~10 + 140 * 0.35 = 59 m over the wall
    climbs_to_60 = (item(0, 0.0, 0.0, z=10.0), item(1, *BEYOND, z=60.0))
    r = check(climbs_to_60)  # ~10 + 50 * 0.35 = 28 m at the wall
    assert (
        r.text
        == "Mission item 1: leg from item 0 passes through building 'tower' (top 40 m) at 28 m"
    )


def test_above_the_top_with_the_clearance_is_accepted_and_just_below_it_is_not() -> None:
    assert check((item(0, *BEYOND, z=40.0 + OBSTACLE_CLEARANCE_M),)).accepted
    assert not check((item(0, *BEYOND, z=40.0 + OBSTACLE_CLEARANCE_M - 0.5),)).accepted


def test_a_waypoint_inside_the_footprint_is_a_point_conflict() -> None:
    r = check((item(0, 55.0, -55.0, z=20.0),))
    assert r.text == "Mission item 0: inside building 'tower' (top 40 m) at 20 m"
    assert [b.kind for b in r.blocked_legs] == [KIND_POINT]  # not reroutable


def test_the_return_leg_flies_at_rtl_return_alt_when_it_is_higher() -> None:
    p = params_with_rtl()
    p.set("RTL_RETURN_ALT", 60.0)
    out_low = (item(0, 150.0, 0.0, z=20.0), item(1, *BEYOND, z=60.0), item(2, cmd=RTL, at=False))
    assert check(out_low, p).accepted  # back from (110, -110) at 60 m: over the tower
    p.set("RTL_RETURN_ALT", 20.0)
    assert check(out_low, p).accepted  # max(60 m where it is, 20 m) is still 60 m
    at_30 = (item(0, 0.0, -110.0, z=30.0), item(1, *BEYOND, z=30.0), item(2, cmd=RTL, at=False))
    r = check(at_30, p)
    assert r.text == (
        "Mission item 2: return leg from item 1 passes through building 'tower' (top 40 m) at 30 m"
    )
    p.set("RTL_RETURN_ALT", 50.0)
    assert check(at_30, p).accepted  # Return climbs to 50 m before it flies home


def test_a_straight_path_is_checked_in_3d() -> None:
    here, target = (0.0, 0.0, -20.0), (BEYOND[0], BEYOND[1], -20.0)
    why = path_through_obstacle(OBSTACLES, here, target)
    assert why == "path passes through building 'tower' (top 40 m) at 20 m"
    assert path_through_obstacle(OBSTACLES, here, (0.0, 100.0, -20.0)) is None  # east: clear
    assert path_through_obstacle(OBSTACLES, (0.0, 0.0, -50.0), (*BEYOND, -50.0)) is None


def test_the_manager_reroutes_round_the_tower_and_the_detour_is_clear() -> None:
    p = params()
    items = (item(0, *BEYOND, z=20.0),)
    res, text = MissionManager(ORIGIN, p, (), OBSTACLES).validate_plan(0, items)
    assert res == DENIED
    assert (
        text == "Mission item 0: leg from home passes through building 'tower' (top 40 m) at 20 m"
    )
    p.set("PLN_REROUTE", 1)
    m = MissionManager(ORIGIN, p, (), OBSTACLES)
    assert m.validate_plan(0, items) == (0, "")
    (fly,) = [o for o in m.on_stored(0, items) if isinstance(o, FlyMission)]
    assert fly.rerouted and len(fly.items) > len(items)
    assert check(fly.items).accepted  # every leg of the detour clear of the tower
    fc = check(items)
    assert [z.name for z in obstacle_zones_for(fc, OBSTACLES)] == ["building 'tower'"]

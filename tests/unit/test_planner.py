"""The route planner: shortest safe paths around zones, GNSS cost, mission rerouting."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_validation import ACCEPTED, validate_plan
from autopilot.navigation.planner import (
    NO_FIX_HDOP,
    GnssCostMap,
    NoRouteError,
    Route,
    RoutePlanner,
    mission_path_ne,
    obstacle_zones,
    plan_route,
    reroute_mission,
    route_margin_m,
)
from autopilot.navigation.zones import Zone, circle_zone, polygon_zone
from autopilot.sitl.maps import nav_map_from_scenario
from sim.gnss_receiver import hdop_map
from sim.world import World, default_scenario, load_scenario

HOME = default_scenario().home


def samples(route: Route, step_m: float = 0.25) -> np.ndarray:
    """Points every ``step_m`` along the route polyline (both ends)."""
    line = LineString(route.points_ne)
    d = np.linspace(0.0, line.length, max(2, math.ceil(line.length / step_m) + 1))
    return np.asarray([line.interpolate(x).coords[0] for x in d])


def min_clearance(route: Route, zone: Zone) -> float:
    return min(zone.distance_m(float(n), float(e)) for n, e in samples(route))


# --- geometry -----------------------------------------------------------------------------------


def test_nothing_in_the_way_gives_the_straight_line() -> None:
    far = circle_zone("far", (500.0, 500.0), 20.0, False, "scenario")
    r = plan_route((0.0, 0.0), (30.0, 40.0), [far], margin_m=5.0)
    assert r.points_ne == [(0.0, 0.0), (30.0, 40.0)]
    assert r.length_m == pytest.approx(50.0)  # 3-4-5 triangle x 10
    assert not r.detoured
    assert r.detour_ratio == pytest.approx(1.0)
    assert r.predicted_hdop_profile == [] and math.isnan(r.max_hdop)


def test_detour_round_a_circle_is_close_to_the_tangent_arc_bound() -> None:
    # zone r = 50 at the origin, margin 10: the path must stay outside R = 60.
    # From (-200, 0) to (200, 0): tangents sqrt(200^2 - 60^2) = sqrt(36400) = 190.788 each,
    # tangent points at acos(60/200) = 1.26610 rad from the axis, so the arc between them
    # spans pi - 2 x 1.26610 = 0.60939 rad = 36.563 m; bound = 2 x 190.788 + 36.563 = 418.14 m.
    z = circle_zone("disk", (0.0, 0.0), 50.0, False, "scenario")
    r = plan_route((-200.0, 0.0), (200.0, 0.0), [z], margin_m=10.0)
    bound = 2.0 * math.sqrt(200.0**2 - 60.0**2) + 60.0 * (math.pi - 2.0 * math.acos(0.3))
    assert bound == pytest.approx(418.14, abs=0.01)
    assert r.detoured
    assert bound <= r.length_m <= 1.02 * bound
    assert min_clearance(r, z) >= 10.0 - 1e-9


def test_margin_grows_with_eph_and_the_route_keeps_it() -> None:
    # 5 m + 3 x 2 m = 11 m; open-sky eph 0 gives the base margin
    assert route_margin_m(2.0, 5.0, 3.0) == pytest.approx(11.0)
    assert route_margin_m(-1.0, 5.0, 3.0) == pytest.approx(5.0)
    z = circle_zone("disk", (0.0, 0.0), 50.0, False, "scenario")
    lengths = []
    for eph in (0.5, 2.0, 6.0):
        m = route_margin_m(eph, 5.0, 3.0)
        r = plan_route((-150.0, 10.0), (150.0, -10.0), [z], margin_m=m)
        assert min_clearance(r, z) >= m - 1e-9
        lengths.append(r.length_m)
    assert lengths[0] < lengths[1] < lengths[2]


def test_polygon_zone_corners_are_turned_with_the_margin() -> None:
    # a 100 m wide wall across the straight line; margin 5: round its ends at e = +-55
    wall = polygon_zone("wall", [(-10.0, -50.0), (-10.0, 50.0), (10.0, 50.0), (10.0, -50.0)],
                        False, "fence")  # fmt: skip
    r = plan_route((-100.0, 0.0), (100.0, 0.0), [wall], margin_m=5.0)
    assert min_clearance(r, wall) >= 5.0 - 1e-9
    # zone + margin reaches e = 55 at n = -10 and n = 10, so any route is at least
    # 2 x hypot(90, 55) + 20 = 230.95 m; the mitred corners (+-15, 55) give
    # 2 x hypot(85, 55) + 30 = 232.48 m, 0.7 % more
    bound = 2 * math.hypot(90.0, 55.0) + 20.0
    assert bound == pytest.approx(230.95, abs=0.01)
    assert bound <= r.length_m <= 1.01 * bound


def test_end_inside_a_zone_is_refused_naming_it() -> None:
    z = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
    with pytest.raises(NoRouteError, match=r"start \(-250.0, 260.0\) is inside zone 'hospital"):
        plan_route((-250.0, 260.0), (0.0, 0.0), [z], margin_m=5.0)
    with pytest.raises(NoRouteError, match=r"goal .* inside zone 'hospital helipad'"):
        plan_route((0.0, 0.0), (-200.0, 250.0), [z], margin_m=5.0)


def test_end_inside_the_margin_band_may_leave_it() -> None:
    # 3 m from the zone with a 10 m margin: allowed out, never into the zone itself
    z = circle_zone("disk", (0.0, 0.0), 50.0, False, "scenario")
    r = plan_route((53.0, 0.0), (-200.0, 0.0), [z], margin_m=10.0)
    assert min_clearance(r, z) > 0.0


def test_walled_off_goal_has_no_route() -> None:
    box = polygon_zone("field", [(-100.0, -100.0), (-100.0, 100.0), (100.0, 100.0),
                                 (100.0, -100.0)], True, "fence")  # fmt: skip
    wall = polygon_zone("wall", [(-150.0, -5.0), (-150.0, 5.0), (150.0, 5.0), (150.0, -5.0)],
                        False, "fence")  # fmt: skip
    with pytest.raises(NoRouteError, match="no route"):
        plan_route((0.0, -50.0), (0.0, 50.0), [box, wall], margin_m=2.0)
    with pytest.raises(NoRouteError, match="outside inclusion zone 'field'"):
        plan_route((0.0, -50.0), (0.0, 150.0), [box], margin_m=2.0)


def test_route_stays_inside_an_l_shaped_inclusion_zone() -> None:
    # L: the square 0..100 x 0..100 minus its north-east quarter 50..100 x 50..100
    ell = polygon_zone("L", [(0.0, 0.0), (0.0, 100.0), (50.0, 100.0), (50.0, 50.0),
                             (100.0, 50.0), (100.0, 0.0)], True, "fence")  # fmt: skip
    r = plan_route((90.0, 10.0), (10.0, 90.0), [ell], margin_m=4.0)
    assert r.detoured  # the straight line crosses the missing quarter
    allowed = ell.geometry.buffer(-4.0 + 1e-6)
    assert all(allowed.covers(Point(p)) for p in samples(r))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    circles=st.lists(
        st.tuples(st.floats(-80, 80), st.floats(-80, 80), st.floats(5, 40)), min_size=1,
        max_size=3,
    ),
    margin=st.floats(0.0, 10.0),
    start=st.tuples(st.floats(-200, 200), st.floats(-200, 200)),
    goal=st.tuples(st.floats(-200, 200), st.floats(-200, 200)),
)  # fmt: skip
def test_any_route_keeps_the_margin_from_every_zone(
    circles: list[tuple[float, float, float]],
    margin: float,
    start: tuple[float, float],
    goal: tuple[float, float],
) -> None:
    zones = [circle_zone(f"c{k}", (n, e), r, False, "fence") for k, (n, e, r) in
             enumerate(circles)]  # fmt: skip
    if any(z.distance_m(*p) < margin + 0.01 for z in zones for p in (start, goal)):
        return  # ends in the margin band have their own test
    try:
        r = plan_route(start, goal, zones, margin_m=margin)
    except NoRouteError as exc:
        assert "no route" in str(exc)  # an end enclosed by overlapping circles
        return
    assert r.length_m >= math.dist(start, goal) - 1e-9
    for z in zones:
        assert min_clearance(r, z) >= margin - 1e-6


# --- obstacles ----------------------------------------------------------------------------------


def test_obstacles_that_reach_the_flight_height_become_zones() -> None:
    sc = nav_map_from_scenario(load_scenario("urban"))
    # depot 10 m: blocks at 12 m (10 > 12 - 5), not at 15 m (10 > 10 is false); ridge 45 m
    # and tower 40 m always; the 22 m lab, wood and 20/24 m canyon blocks at both heights
    names15 = {z.name for z in obstacle_zones(sc, 15.0, 5.0)}
    names12 = {z.name for z in obstacle_zones(sc, 12.0, 5.0)}
    assert "obstacle depot" in names12 and "obstacle depot" not in names15
    assert {"obstacle tower", "obstacle ridge", "obstacle canyon east block"} <= names15
    assert {z.name for z in obstacle_zones(sc, 60.0, 5.0)} == set()


# --- GNSS cost ----------------------------------------------------------------------------------


def poor_square_map(hdop_ok: float = 1.5) -> GnssCostMap:
    """HDOP 1 on -300..300 (10 m grid) except 5 on |n| <= 50, |e| <= 40; nodes at the
    square's corners grown by 20 m."""
    ax = np.arange(-300.0, 301.0, 10.0)
    nn, ee = np.meshgrid(ax, ax, indexing="ij")
    hd = np.where((np.abs(nn) <= 50.0) & (np.abs(ee) <= 40.0), 5.0, 1.0)
    nodes = [(70.0, 60.0), (70.0, -60.0), (-70.0, 60.0), (-70.0, -60.0)]
    return GnssCostMap(ax, ax, hd, hdop_ok=hdop_ok, nodes_ne=nodes)


def test_gnss_cost_of_a_straight_edge_is_length_times_one_plus_weighted_excess() -> None:
    # along n = 0 from e = -200 to 200: excess 5 - 1.5 = 3.5 on |e| <= 40, ramping to 0 at
    # |e| = 50; the 40 midpoints (e = -195, -185, ...) give 8 x 3.5 + 2 x 1.75 = 31.5, mean
    # 0.7875; weight 0.05 -> 400 x (1 + 0.05 x 0.7875) = 415.75. The way round via the
    # corner nodes (+-70, +-60) is 2 x hypot(70, 140) + 120 = 433.05 m: dearer, so straight.
    m = poor_square_map()
    r = plan_route((0.0, -200.0), (0.0, 200.0), [], margin_m=5.0, gnss_cost=m, weight=0.05)
    assert not r.detoured
    assert r.cost == pytest.approx(415.75)
    assert r.max_hdop == pytest.approx(5.0)


def test_gnss_weight_sends_the_route_round_a_poor_area() -> None:
    # weight 0: the straight 400 m through HDOP 5; weight 1: straight costs
    # 400 x 1.7875 = 715 > 433.05 for the way round the square
    m = poor_square_map()
    through = plan_route((0.0, -200.0), (0.0, 200.0), [], margin_m=5.0, gnss_cost=m, weight=0.0)
    around = plan_route((0.0, -200.0), (0.0, 200.0), [], margin_m=5.0, gnss_cost=m, weight=1.0)
    assert through.length_m == pytest.approx(400.0) and through.max_hdop == pytest.approx(5.0)
    assert around.detoured
    assert around.length_m == pytest.approx(2 * math.hypot(70.0, 140.0) + 120.0)
    assert around.max_hdop == pytest.approx(1.0)
    d = [x for x, _ in around.predicted_hdop_profile]
    assert d[0] == 0.0 and d[-1] == pytest.approx(around.length_m)
    assert all(b - a <= 10.0 + 1e-9 for a, b in itertools.pairwise(d))


def test_predicted_map_folds_in_degraded_areas_and_missing_satellites() -> None:
    # the radio-mast area (n -350..-250, e -150..0) adds 4 m: HDOP_eff = sqrt(h^2 + 4^2)
    w = World(load_scenario("urban"))
    nav_map = nav_map_from_scenario(load_scenario("urban"))
    m = GnssCostMap.predict(nav_map, 90.0, [15.0], extent_m=400.0, step_m=50.0)
    hd, count = hdop_map(w, 90.0, 400.0, 50.0, height_agl_m=15.0)
    i, j = (-300 + 400) // 50, (-100 + 400) // 50
    assert count[i, j] >= 6
    expected = math.sqrt(hd[i, j] ** 2 + 16.0)
    assert m.hdop(np.asarray([[-300.0, -100.0]]), 15.0)[0] == pytest.approx(expected)
    assert expected > 4.0
    # asking for more satellites than anywhere has: no usable fix anywhere
    none = GnssCostMap.predict(
        nav_map, 90.0, [15.0], extent_m=100.0, step_m=50.0, min_satellites=40
    )
    assert np.all(none.hdop_grid == NO_FIX_HDOP)


def test_cost_map_interpolates_between_heights() -> None:
    ax = np.asarray([-10.0, 0.0, 10.0])
    layers = np.stack([np.full((3, 3), 4.0), np.full((3, 3), 1.0)])
    m = GnssCostMap(ax, ax, layers, heights_m=(10.0, 20.0))
    p = np.asarray([[0.0, 0.0]])
    # halfway between 4 (10 m) and 1 (20 m): 2.5; below the lowest layer it holds 4
    assert m.hdop(p, 15.0)[0] == pytest.approx(2.5)
    assert m.hdop(p, 2.0)[0] == pytest.approx(4.0)
    # the excess grid is interpolated: (max(4 - 1.5, 0) + max(1 - 1.5, 0)) / 2 = 1.25
    assert m.excess(p, 15.0)[0] == pytest.approx(1.25)


# --- missions -----------------------------------------------------------------------------------


def wp(seq: int, n: float, e: float, alt: float = 20.0, cmd: int = 16, frame: int = 3,
       p1: float = 0.0) -> MissionItem:  # fmt: skip
    lat, lon, _ = HOME.to_geodetic(n, e, 0.0)
    return MissionItem(seq, frame, cmd, 1 if seq == 0 else 0, 1, p1, 0.0, 0.0, math.nan,
                       round(lat * 1e7), round(lon * 1e7), alt)  # fmt: skip


def test_reroute_inserts_waypoints_renumbers_and_validates() -> None:
    helipad = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
    items = (
        MissionItem(0, 3, 22, 1, 1, 0.0, 0.0, 0.0, math.nan, 0, 0, 20.0),  # take-off here
        wp(1, -250.0, 100.0),
        wp(2, -250.0, 400.0),  # the leg 1 -> 2 crosses the helipad
        MissionItem(3, 2, 177, 0, 1, 2.0, 1.0, 0.0, 0.0, 0, 0, 0.0),  # DO_JUMP to item 2
        MissionItem(4, 2, 20, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0),  # RTL
    )
    out = reroute_mission(items, [helipad], HOME, margin_m=6.0)
    k = len(out) - len(items)
    assert k >= 2
    assert [it.seq for it in out] == list(range(len(out)))
    assert validate_plan(0, out) == (ACCEPTED, "")
    new = out[2 : 2 + k]
    assert all(it.command == 16 and it.frame == 3 and it.z == 20.0 and it.param2 == 1.0
               for it in new)  # fmt: skip
    assert out[2 + k].x == items[2].x  # the leg's end follows the inserted corners
    assert out[3 + k].command == 177 and out[3 + k].param1 == 2 + k
    # every leg of the new mission keeps margin + acceptance (6 + 1 m) from the helipad
    path = mission_path_ne(out, HOME)
    planner = RoutePlanner([helipad], margin_m=7.0 - 0.05)
    assert all(planner.segment_clear(a, b) for a, b in itertools.pairwise(path))
    # nothing to do for a mission that is already clear
    assert reroute_mission(items, [], HOME, margin_m=6.0) == items


def test_reroute_names_the_item_whose_leg_cannot_be_routed() -> None:
    helipad = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
    items = (wp(0, 0.0, 0.0), wp(1, -250.0, 250.0))
    with pytest.raises(NoRouteError, match=r"mission item 1: goal .* 'hospital helipad'"):
        reroute_mission(items, [helipad], HOME, margin_m=5.0)


def test_reroute_of_chosen_legs_uses_the_gnss_cost() -> None:
    # the straight leg through the poor square is clear of zones, so it is rerouted only
    # when asked for; then it bends round the square as plan_route does
    m = poor_square_map()
    items = (wp(0, 0.0, -200.0), wp(1, 0.0, 200.0))
    assert reroute_mission(items, [], HOME, margin_m=0.0, gnss_cost=m, weight=1.0) == items
    out = reroute_mission(items, [], HOME, margin_m=0.0, gnss_cost=m, weight=1.0, legs={1},
                          launch_ne=(0.0, -200.0))  # fmt: skip
    assert len(out) == 4
    path = mission_path_ne(out, HOME, launch_ne=(0.0, -200.0))
    assert all(abs(n) >= 69.0 for n, _ in path[2:4])

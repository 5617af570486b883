"""Survey pattern generators: geometry by hand, coverage, zones, and valid missions."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.mission_item import MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.mission_validation import ACCEPTED, validate_item, validate_plan
from autopilot.navigation.zones import circle_zone, polygon_zone
from autopilot.tools import survey_lawnmower
from autopilot.tools import survey_patterns as sp

RECT = Polygon([(0.0, 0.0), (200.0, 0.0), (200.0, 100.0), (0.0, 100.0)])
"""200 m north x 100 m east."""
L_SHAPE = Polygon([(0, 0), (200, 0), (200, 60), (60, 60), (60, 200), (0, 200)])
"""An L: a 200 x 60 m arm along north and a 60 x 200 m arm along east, sharing a corner."""


def _inside(geom: Polygon, seg: tuple[sp.PointNE, sp.PointNE]) -> bool:
    return bool(geom.buffer(1e-6).covers(LineString(seg)))


# --- camera geometry -------------------------------------------------------------------


def test_footprint_and_spacing_at_50_m_with_45_deg_fov() -> None:
    # 2 * 50 * tan(22.5°) = 100 * 0.414214 = 41.4214 m; spacing 41.4214 * 0.8 = 33.137 m
    w = sp.footprint_width_m(50.0, math.radians(45.0))
    assert w == pytest.approx(41.4214, abs=1e-4)
    assert sp.line_spacing_m(w, 0.2) == pytest.approx(33.1371, abs=1e-4)


@pytest.mark.parametrize(("alt", "fov"), [(0.0, 45.0), (-5.0, 45.0), (50.0, 0.0), (50.0, 180.0)])
def test_footprint_refuses_impossible_geometry(alt: float, fov: float) -> None:
    with pytest.raises(ValueError):
        sp.footprint_width_m(alt, math.radians(fov))


def test_overlap_must_leave_a_gap_between_lines() -> None:
    with pytest.raises(ValueError, match="overlap"):
        sp.line_spacing_m(40.0, 1.0)


# --- lawnmower -------------------------------------------------------------------------


def test_min_width_direction_of_a_rectangle_is_along_its_long_side() -> None:
    bearing, width = sp.min_width_bearing(RECT)
    assert bearing == pytest.approx(0.0, abs=1e-9)  # lines along north
    assert width == pytest.approx(100.0)


def test_lawnmower_over_200_by_100_m_rectangle_hand_computed() -> None:
    # swath w = 41.421 m, spacing s = 33.137 m, lines along north (width W = 100 m):
    # n = ceil((W - w) / s) + 1 = ceil(58.579 / 33.137) + 1 = ceil(1.768) + 1 = 3 lines,
    # centred: east = 50 - 33.137, 50, 50 + 33.137 = 16.863, 50, 83.137;
    # path = 3 x 200 m + 2 x 33.137 m (the steps between lines) = 666.274 m
    lm = sp.lawnmower(RECT, sp.footprint_width_m(50.0, math.radians(45.0)), 0.2)
    assert len(lm.lines_ne_m) == 3
    east = sorted(seg[0][1] for seg in lm.lines_ne_m)
    assert east == pytest.approx([16.863, 50.0, 83.137], abs=1e-3)
    for (n0, e0), (n1, e1) in lm.lines_ne_m:
        assert e0 == pytest.approx(e1)
        assert abs(n1 - n0) == pytest.approx(200.0)
    assert lm.path_length_m == pytest.approx(666.274, abs=1e-3)
    assert lm.coverage_fraction >= 0.99
    # boustrophedon: consecutive lines flown in opposite directions, starting near home (0, 0)
    assert lm.waypoints_ne_m[0] == pytest.approx((0.0, 16.863), abs=1e-3)
    dirs = [math.copysign(1.0, b[0] - a[0]) for a, b in lm.lines_ne_m]
    assert dirs == [1.0, -1.0, 1.0]


def test_turnaround_extends_each_line_beyond_both_ends() -> None:
    # 3 lines of 200 + 2 x 15 m, and the steps between them: 3 x 230 + 2 x 33.137 = 756.274 m
    lm = sp.lawnmower(RECT, sp.footprint_width_m(50.0, math.radians(45.0)), 0.2, turnaround_m=15.0)
    assert lm.waypoints_ne_m[0] == pytest.approx((-15.0, 16.863), abs=1e-3)
    assert lm.path_length_m == pytest.approx(756.274, abs=1e-3)
    assert lm.coverage_fraction >= 0.99


def test_given_bearing_is_used() -> None:
    # lines along east across the 200 m extent: n = ceil((200 - 20) / 16) + 1 = 13 lines of 100 m
    lm = sp.lawnmower(RECT, 20.0, 0.2, bearing_rad=math.pi / 2)
    assert len(lm.lines_ne_m) == 13
    for seg in lm.lines_ne_m:
        assert seg[0][0] == pytest.approx(seg[1][0])
        assert abs(seg[1][1] - seg[0][1]) == pytest.approx(100.0)


@pytest.mark.parametrize("bearing", [None, 0.0, math.pi / 2, 0.3])
def test_concave_l_shape_lines_stay_inside(bearing: float | None) -> None:
    lm = sp.lawnmower(L_SHAPE, 20.0, 0.2, bearing_rad=bearing)
    assert lm.lines_ne_m
    for seg in lm.lines_ne_m:
        assert _inside(L_SHAPE, seg)
    assert lm.coverage_fraction > 0.9


def test_l_shape_is_flown_as_cells_without_crossing_the_notch() -> None:
    # Lines along north (bearing 0): lines with east < 60 cross the full 200 m arm, lines with
    # east > 60 only the 60 m arm; every connecting leg between lines must stay inside the L.
    lm = sp.lawnmower(L_SHAPE, 20.0, 0.2, bearing_rad=0.0)
    wps = lm.waypoints_ne_m
    inside_legs = sum(_inside(L_SHAPE, (a, b)) for a, b in itertools.pairwise(wps))
    assert inside_legs == len(wps) - 1


def test_polygon_inside_a_zone_has_nothing_to_cover() -> None:
    zone = circle_zone("z", (100.0, 50.0), 500.0, False, "scenario")
    with pytest.raises(ValueError, match="nothing to cover"):
        sp.lawnmower(RECT, 20.0, 0.2, zones=[zone])


def test_lawnmower_around_an_exclusion_zone_never_enters_it() -> None:
    zone = circle_zone("helipad", (100.0, 50.0), 20.0, False, "scenario")
    lm = sp.lawnmower(RECT, 20.0, 0.2, zones=[zone], margin_m=5.0)
    grown = zone.geometry.buffer(5.0 - 1e-6)
    for seg in lm.lines_ne_m:
        assert not LineString(seg).intersects(grown)
    assert sp.legs_entering(lm.waypoints_ne_m, [zone]) == ()
    # the hole (radius 25 m ≈ 1963 m² of 20000 m²) is not counted as area to cover
    assert lm.area.area == pytest.approx(20000.0 - math.pi * 25.0**2, rel=2e-3)
    assert lm.coverage_fraction > 0.97


@settings(max_examples=25, deadline=None)
@given(
    radii=st.lists(st.floats(40.0, 150.0), min_size=5, max_size=9),
    swath=st.floats(10.0, 60.0),
    overlap=st.floats(0.0, 0.6),
)
def test_lines_inside_any_star_shaped_area(
    radii: list[float], swath: float, overlap: float
) -> None:
    k = len(radii)
    poly = Polygon(
        [
            (r * math.cos(2 * math.pi * i / k), r * math.sin(2 * math.pi * i / k))
            for i, r in enumerate(radii)
        ]
    )
    lm = sp.lawnmower(poly, swath, overlap)
    assert len(lm.waypoints_ne_m) == 2 * len(lm.lines_ne_m)
    for seg in lm.lines_ne_m:
        assert _inside(poly, seg)
    assert 0.0 < lm.coverage_fraction <= 1.0 + 1e-9


# --- search patterns -------------------------------------------------------------------


def test_expanding_square_legs_and_turns() -> None:
    # legs s, s, 2s, 2s, 3s, 3s with s = 20 m, first north, turning right (clockwise)
    pts = sp.expanding_square((100.0, -50.0), 20.0, 6)
    assert pts[0] == (100.0, -50.0)
    legs = [math.dist(a, b) for a, b in itertools.pairwise(pts)]
    assert legs == pytest.approx([20.0, 20.0, 40.0, 40.0, 60.0, 60.0])
    # N 20, E 20, S 40, W 40, N 60, E 60: ends at (100 - 20 + 60, -50 - 20 + 60) = (140, -10)
    assert pts[-1] == pytest.approx((140.0, -10.0))
    assert pts[2] == pytest.approx((120.0, -30.0))


def test_expanding_square_turning_left_mirrors() -> None:
    pts = sp.expanding_square((0.0, 0.0), 10.0, 2, clockwise=False)
    assert pts[2] == pytest.approx((10.0, -10.0))


def test_helix_radius_and_climb() -> None:
    pts = sp.helix(
        (50.0, 20.0),
        radius_m=3.0,
        turns=2.0,
        start_alt_m=10.0,
        climb_per_turn_m=4.0,
        points_per_turn=12,
    )
    assert len(pts) == 25  # 2 turns x 12 points + the closing point
    for n, e, _ in pts:
        assert math.hypot(n - 50.0, e - 20.0) == pytest.approx(3.0)
    # altitude 10 + 4 m per turn: 30° steps climb 4 / 12 = 0.333 m
    assert [p[2] for p in pts[:3]] == pytest.approx([10.0, 10.3333, 10.6667], abs=1e-4)
    assert pts[-1][2] == pytest.approx(18.0)
    # thesis phase: starts south of the centre, then heads east (counter-clockwise on a map)
    assert pts[0][:2] == pytest.approx((47.0, 20.0))
    assert pts[3][:2] == pytest.approx((50.0, 23.0))


def test_thesis_expanding_helix_matches_its_formula() -> None:
    # x = r(t)(1 - cos 0.9 t), y = r(t) sin 0.9 t, r(t) = 3 + 0.2 t; waypoint i at θ = i·30°,
    # t = θ / 0.9. At i = 3: t = (π/2)/0.9 = 1.7453 s, r = 3.3491 m -> (3.3491, 3.3491).
    pts = sp.thesis_helix(
        (0.0, 0.0), start_alt_m=10.0, turns=2.0, climb_per_turn_m=0.0, expanding=True
    )
    for i, (n, e, _) in enumerate(pts):
        t = math.radians(30.0 * i) / 0.9
        r = 3.0 + 0.2 * t
        assert (n, e) == pytest.approx((r * (1 - math.cos(0.9 * t)), r * math.sin(0.9 * t)))
    assert pts[3][:2] == pytest.approx((3.3491, 3.3491), abs=1e-4)
    assert pts[12][:2] == pytest.approx((0.0, 0.0), abs=1e-9)  # every loop returns to the start


def test_spiral_grows_by_the_growth_per_turn() -> None:
    pts = sp.helix(
        (0.0, 0.0),
        radius_m=5.0,
        turns=3.0,
        start_alt_m=20.0,
        climb_per_turn_m=0.0,
        growth_per_turn_m=2.0,
        points_per_turn=8,
    )
    radii = [math.hypot(n, e) for n, e, _ in pts[::8]]
    assert radii == pytest.approx([5.0, 7.0, 9.0, 11.0])


# --- perimeter -------------------------------------------------------------------------


def test_fire_polygon_from_detections() -> None:
    poly = sp.fire_polygon([(0.0, 0.0), (40.0, 0.0), (40.0, 30.0), (30.0, 10.0)], 0.0)
    assert poly.area == pytest.approx(600.0)  # the hull: triangle (0,0), (40,0), (40,30)
    with pytest.raises(ValueError, match="buffer"):
        sp.fire_polygon([(0.0, 0.0)], 0.0)
    # one detection grown by 10 m: a disc of area ≈ π·10² (polygon approximation)
    assert sp.fire_polygon([(5.0, 5.0)], 10.0).area == pytest.approx(math.pi * 100, rel=3e-3)


def test_perimeter_points_at_standoff_and_looking_inward() -> None:
    fire = Polygon([(0, 0), (60, 10), (70, 50), (20, 60), (-10, 30)])
    orbit = sp.perimeter_orbit(fire, 25.0, laps=2, spacing_m=8.0, start_ne_m=(-100.0, 0.0))
    wps = orbit.waypoints_ne_m
    for p in wps:
        assert fire.exterior.distance(Point(p)) == pytest.approx(25.0, rel=2e-3)
    assert wps[0] == pytest.approx(wps[-1])
    # two laps: total about 2 x perimeter of the grown fire (2π·25 = 157 m added per lap)
    lap = fire.length + 2 * math.pi * 25.0
    assert orbit.path_length_m == pytest.approx(2 * lap, rel=0.01)
    for (n, e), yaw in zip(wps, orbit.yaw_deg, strict=True):
        look = Point(n + 25.0 * math.cos(math.radians(yaw)), e + 25.0 * math.sin(math.radians(yaw)))
        assert fire.exterior.distance(look) < 0.2  # 25 m along the yaw lands on the edge
    # clockwise on the map: the signed area in (east, north) axes is negative
    xy = [(e, n) for n, e in wps]
    signed = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in itertools.pairwise(xy))
    assert signed < 0.0


def test_perimeter_starts_nearest_the_vehicle() -> None:
    fire = Polygon([(0, 0), (40, 0), (40, 40), (0, 40)])
    orbit = sp.perimeter_orbit(fire, 10.0, start_ne_m=(100.0, 20.0))
    assert orbit.waypoints_ne_m[0] == pytest.approx((50.0, 20.0))


# --- exclusion zones -------------------------------------------------------------------


def test_leg_through_a_zone_is_bent_around_the_near_side() -> None:
    zone = circle_zone("z", (0.0, 5.0), 20.0, False, "scenario")  # centre 5 m east of the leg
    path, blocked = sp.avoid_exclusions([(-100.0, 0.0), (100.0, 0.0)], [zone], 10.0)
    assert blocked == ()
    assert sp.legs_entering(path, [zone]) == ()
    assert len(path) > 2
    # the short way round passes west of the zone, at its 30 m margin: e ≈ 5 - 30 = -25
    # (the planner turns on a polygon circumscribing the grown circle: up to ~1 m further)
    assert -26.0 <= min(p[1] for p in path) <= -25.0
    assert max(p[1] for p in path) < 1e-6


def test_clear_legs_are_left_alone() -> None:
    zone = polygon_zone("z", [(50, 50), (60, 50), (60, 60), (50, 60)], False, "scenario")
    pts = [(0.0, 0.0, 30.0), (100.0, 0.0, 30.0)]
    assert sp.avoid_exclusions(pts, [zone], 5.0) == (tuple(pts), ())


# --- mission items ---------------------------------------------------------------------


def _valid(items: tuple[MissionItem, ...]) -> None:
    assert all(validate_item(it) == ACCEPTED for it in items)
    assert validate_plan(MISSION_TYPE_MISSION, items) == (ACCEPTED, "")


def test_mission_items_order_and_validity() -> None:
    pts = [(10.0, 0.0), (10.0, 50.0), (40.0, 50.0)]
    items = sp.to_mission_items(
        pts, PX4_SITL_HOME, 30.0, 6.0, camera=sp.CameraPlan(distance_m=12.0), gimbal=sp.GimbalPlan()
    )
    _valid(items)
    cmds = [it.command for it in items]
    assert cmds == [22, 178, 1000, 16, 206, 16, 16, 206, 20]
    assert [it.seq for it in items] == list(range(9))
    assert items[0].current == 1 and all(it.current == 0 for it in items[1:])
    assert {it.frame for it in items if it.command in (16, 22)} == {6}
    assert items[1].param2 == 6.0 and items[2].param1 == -90.0
    assert items[4].param1 == 12.0 and items[7].param1 == 0.0
    assert all(it.z == 30.0 for it in items if it.command == 16)
    lat, lon, _ = PX4_SITL_HOME.to_geodetic(10.0, 50.0, 0.0)
    assert (items[5].x, items[5].y) == (round(lat * 1e7), round(lon * 1e7))


def test_interval_camera_mount_gimbal_roi_and_yaw() -> None:
    pts = [(0.0, 30.0, 20.0), (30.0, 0.0, 25.0)]
    items = sp.to_mission_items(
        pts,
        PX4_SITL_HOME,
        20.0,
        4.0,
        rtl=False,
        camera=sp.CameraPlan(interval_s=2.0),
        gimbal=sp.GimbalPlan(-45.0, "mount"),
        roi_ne_m=(0.0, 0.0),
        yaw_deg=[270.0, 180.0],
    )
    _valid(items)
    assert [it.command for it in items] == [22, 178, 205, 195, 16, 2000, 16, 2001, 197]
    assert items[5].param2 == 2.0
    assert [it.param4 for it in items if it.command == 16] == [270.0, 180.0]
    assert [it.z for it in items if it.command == 16] == [20.0, 25.0]


def test_route_hook_result_is_renumbered_and_validated() -> None:
    seen: list[int] = []

    def route(items: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
        seen.append(len(items))
        extra = items[2]  # fly the first waypoint twice
        return (*items[:3], extra, *items[3:])

    items = sp.to_mission_items([(10.0, 0.0)], PX4_SITL_HOME, 30.0, 5.0, route=route)
    assert seen == [4]
    assert [it.seq for it in items] == [0, 1, 2, 3, 4]
    _valid(items)


def test_bad_mission_arguments_raise() -> None:
    with pytest.raises(ValueError, match="speed"):
        sp.to_mission_items([(0.0, 0.0)], PX4_SITL_HOME, 30.0, 60.0)
    with pytest.raises(ValueError, match="yaw"):
        sp.to_mission_items([(0.0, 0.0)], PX4_SITL_HOME, 30.0, 5.0, yaw_deg=[1.0, 2.0])
    with pytest.raises(ValueError, match="waypoints"):
        sp.to_mission_items([], PX4_SITL_HOME, 30.0, 5.0)


@settings(max_examples=30, deadline=None)
@given(
    n=st.floats(-50.0, 250.0),
    e=st.floats(-50.0, 150.0),
    r=st.floats(5.0, 40.0),
    margin=st.floats(2.0, 15.0),
)
def test_no_generated_leg_enters_a_zone(n: float, e: float, r: float, margin: float) -> None:
    zone = circle_zone("z", (n, e), r, False, "scenario")
    try:
        lm = sp.lawnmower(RECT, 20.0, 0.2, zones=[zone], margin_m=margin)
    except ValueError:
        return  # the zone swallowed the area, or left slivers too thin for a line
    path, blocked = sp.avoid_exclusions([(-300.0, -300.0), *lm.waypoints_ne_m], [zone], margin)
    assert blocked == ()
    assert sp.legs_entering(path, [zone]) == ()
    for seg in lm.lines_ne_m:
        assert _inside(RECT, seg)


def test_cell_order_is_the_shortest_tour_of_the_cells() -> None:
    # three one-line cells; brute force over 3! orders x 4 corners each equals the planner
    cells = [[(0, 0.0, 50.0)], [(1, 200.0, 260.0)], [(2, -100.0, -20.0)]]
    ys = [0.0, 100.0, 30.0]
    start = (0.0, -50.0)

    def tour(segs: list[tuple[sp.PointNE, sp.PointNE]]) -> float:
        pts = [start, *[p for s in segs for p in s], start]
        return sp.path_length_m(pts)

    best = min(
        tour(
            [
                seg
                for c, o in zip(perm, corners, strict=True)
                for seg in survey_lawnmower._cell_path(cells[c], ys, o[0], o[1])
            ]
        )
        for perm in itertools.permutations(range(3))
        for corners in itertools.product(itertools.product((True, False), repeat=2), repeat=3)
    )
    assert tour(survey_lawnmower._order_cells(cells, ys, start)) == pytest.approx(best)

"""World / scenario: the default scenario, validation errors naming the field, terrain,
line of sight against obstacle prisms and terrain, areas, multipath exposure."""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.lib.geodesy import PX4_SITL_HOME
from sim.world import (
    LOS_ATTENUATED,
    LOS_BLOCKED,
    LOS_CLEAR,
    Scenario,
    ScenarioError,
    World,
    default_scenario,
    distance_to_polygon_m,
    load_scenario,
    point_in_polygon,
    resolve_scenario,
    scenario_from_mapping,
    shipped_scenario_names,
)

HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}


def box(n0: float, n1: float, e0: float, e1: float) -> list[list[float]]:
    return [[n0, e0], [n0, e1], [n1, e1], [n1, e0]]


def world_of(*obstacles: dict[str, Any], terrain: dict[str, Any] | None = None) -> World:
    data: dict[str, Any] = {"home": dict(HOME), "obstacles": list(obstacles)}
    if terrain is not None:
        data["terrain"] = terrain
    return World(scenario_from_mapping(data))


# A wall east of home: footprint n -50..50, e 10..20, 20 m tall.
WALL = {"name": "wall", "kind": "building", "height_m": 20.0, "polygon_ne_m": box(-50, 50, 10, 20)}


# --- the default scenario ------------------------------------------------------------------


def test_urban_scenario_loads_with_what_the_issue_asks_for() -> None:
    s = load_scenario("urban")  # the built-up area that was the default world
    assert isinstance(s, Scenario)
    assert s.home == PX4_SITL_HOME
    kinds = [o.kind for o in s.obstacles]
    buildings = [o for o in s.obstacles if o.kind == "building"]
    assert len(buildings) >= 3
    assert all(10.0 <= b.height_m <= 40.0 for b in buildings)
    assert "canopy" in kinds
    assert len(s.no_fly_zones) == 1
    assert len(s.degraded_areas) == 1
    names = {o.name for o in s.obstacles}
    assert {"canyon west block", "canyon east block"} <= names


def test_urban_lab_given_in_lat_lon_lands_where_its_comment_says() -> None:
    lab = next(o for o in load_scenario("urban").obstacles if o.name == "lab")
    # the vertices are to_geodetic(n, e) of n -60..-30, e 40..80 rounded to 1e-7 degree,
    # i.e. to 1.1 cm north and 0.75 cm east: converted back they are within 2 cm
    for (n, e), (n0, e0) in zip(lab.polygon_ne_m, box(-60, -30, 40, 80), strict=True):
        assert n == pytest.approx(n0, abs=0.02)
        assert e == pytest.approx(e0, abs=0.02)


def test_urban_street_canyon_hides_the_sky_across_the_street_not_along_it() -> None:
    w = World(load_scenario("urban"))
    p = (50.0, 150.0, -2.0)  # mid-street (e 140..160), 2 m up
    # toward the east block (20 m tall, face 10 m away): blocked while tan(el) < 18 / 10,
    # el < 60.9 deg
    assert w.line_of_sight_blocked(p, math.radians(90), math.radians(58))
    assert not w.line_of_sight_blocked(p, math.radians(90), math.radians(63))
    # toward the west block (24 m, 10 m away): el < atan(22 / 10) = 65.6 deg
    assert w.line_of_sight_blocked(p, math.radians(270), math.radians(64))
    assert not w.line_of_sight_blocked(p, math.radians(270), math.radians(67))
    # along the street (az 0) the ray stays between the blocks: clear even low
    assert not w.line_of_sight_blocked(p, 0.0, math.radians(12))


# --- validation ----------------------------------------------------------------------------


def base_mapping() -> dict[str, Any]:
    return {
        "name": "t",
        "seed": 3,
        "home": dict(HOME),
        "obstacles": [
            {"kind": "building", "height_m": 10.0, "polygon_ne_m": box(0, 10, 0, 10)},
            {"kind": "canopy", "height_m": 15.0, "polygon_ne_m": box(20, 30, 0, 10)},
            {"kind": "ridge", "height_m": 30.0, "polygon_ne_m": box(40, 50, 0, 10)},
        ],
        "no_fly_zones": [{"center_ne_m": [100.0, 100.0], "radius_m": 20.0}],
        "gps_degraded": [{"polygon_ne_m": box(-10, 0, -10, 0), "extra_error_m": 2.0}],
        "wind": {"speed_m_s": 5.0, "from_deg": 270.0, "turbulence": "light"},
    }


def edited(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """base_mapping with the item at ``path`` set (or deleted when value is ...)."""
    m = copy.deepcopy(base_mapping())
    node: Any = m
    for key in path[:-1]:
        node = node[key]
    if value is ...:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return m


def test_base_mapping_is_valid() -> None:
    s = scenario_from_mapping(base_mapping())
    assert [o.kind for o in s.obstacles] == ["building", "canopy", "ridge"]
    assert s.seed == 3
    assert s.wind.w20_m_s == pytest.approx(7.7)
    # wind from the west (270) blows toward the east: (0, +5, 0)
    vn, ve, vd = s.wind.velocity_ned_m_s
    assert (vn, ve, vd) == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("obstacles", 2, "height_m"), 0.0, "obstacles[2].height_m: must be > 0"),
        (("obstacles", 1, "height_m"), "tall", "obstacles[1].height_m: expected a number"),
        (("obstacles", 0, "kind"), "tower", "obstacles[0].kind: must be one of"),
        (("obstacles", 0, "hieght_m"), 3.0, "obstacles[0].hieght_m: unknown field"),
        (("obstacles", 0, "polygon_ne_m"), [[0, 0], [1, 1]], "obstacles[0].polygon_ne_m: needs"),
        (
            ("obstacles", 0, "polygon_ne_m"),
            [[0, 0], [10, 10], [0, 10], [10, 0]],  # a bow tie
            "obstacles[0].polygon_ne_m: edges cross",
        ),
        (
            ("obstacles", 0, "polygon_ne_m"),
            [[0, 0], [1, 1], [2, 2]],
            "obstacles[0].polygon_ne_m: has no area",
        ),
        (("obstacles", 0, "polygon_ne_m", 1), [0, "x"], "obstacles[0].polygon_ne_m[1][1]"),
        (("obstacles", 0, "polygon_ne_m"), ..., "obstacles[0].polygon_ne_m: missing"),
        (("home", "lat_deg"), 95.0, "home.lat_deg: must be in"),
        (("home", "alt_m"), ..., "home.alt_m: missing"),
        (("home",), ..., "home: missing"),
        (("seed",), -1, "seed: must be an integer >= 0"),
        (("wind", "turbulence"), "strong", "wind.turbulence: must be one of"),
        (("wind", "from_deg"), 360.0, "wind.from_deg: must be in [0, 360)"),
        (("no_fly_zones", 0, "radius_m"), -5.0, "no_fly_zones[0].radius_m: must be > 0"),
        (("gps_degraded", 0, "extra_error_m"), -1.0, "gps_degraded[0].extra_error_m: must be >="),
        (("gps_degraded", 0, "jamming"), 1, "gps_degraded[0].jamming: expected true or false"),
        (("colour",), "red", "colour: unknown field"),
        (("obstacles",), {"kind": "building"}, "obstacles: must be an array of tables"),
    ],
)
def test_validation_errors_name_the_field(path: tuple[Any, ...], value: Any, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping(edited(path, value))
    assert str(err.value).startswith(message), str(err.value)


def test_polygon_in_both_forms_is_refused() -> None:
    m = edited(("obstacles", 0, "polygon_latlon_deg"), [[47.0, 8.0], [47.1, 8.0], [47.1, 8.1]])
    with pytest.raises(ScenarioError, match=r"^obstacles\[0\]: give polygon_ne_m or"):
        scenario_from_mapping(m)


def test_no_fly_zone_needs_a_shape() -> None:
    m = edited(("no_fly_zones", 0), {"name": "x"})
    with pytest.raises(ScenarioError, match=r"^no_fly_zones\[0\]: needs polygon_ne_m"):
        scenario_from_mapping(m)


def test_ragged_terrain_grid_is_refused() -> None:
    m = base_mapping()
    m["terrain"] = {
        "kind": "grid",
        "origin_ne_m": [0.0, 0.0],
        "spacing_m": 10.0,
        "heights_m": [[0.0, 1.0], [0.0]],
    }
    with pytest.raises(ScenarioError, match=r"^terrain.heights_m\[1\]: has 1 heights"):
        scenario_from_mapping(m)


def test_load_scenario_reports_missing_file_and_bad_toml(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"no-such\.toml"):
        load_scenario(tmp_path / "no-such.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("home = {lat_deg = \n")
    with pytest.raises(ScenarioError, match=r"bad\.toml"):
        load_scenario(bad)


def test_load_scenario_reads_a_file_with_closed_ring_and_lat_lon(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(
        """
        seed = 7
        [home]
        lat_deg = 47.397742
        lon_deg = 8.545594
        alt_m = 488.0
        [[obstacles]]
        kind = "building"
        height_m = 12.0
        polygon_ne_m = [[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0], [0.0, 0.0]]
        [[gps_degraded]]
        polygon_latlon_deg = [[47.3977, 8.5455], [47.3978, 8.5455], [47.3978, 8.5456]]
        outage = true
        """
    )
    s = load_scenario(f)
    assert s.seed == 7
    assert len(s.obstacles[0].polygon_ne_m) == 4  # the repeated closing vertex is dropped
    assert s.degraded_areas[0].outage
    assert s.obstacles[0].name == "building 0"


# --- geometry ------------------------------------------------------------------------------


@given(st.floats(-20, 20), st.floats(-20, 20))
def test_point_in_rectangle_matches_its_bounds(n: float, e: float) -> None:
    rect = ((-5.0, -3.0), (-5.0, 7.0), (4.0, 7.0), (4.0, -3.0))
    strictly_inside = -5 < n < 4 and -3 < e < 7
    strictly_outside = not (-5 <= n <= 4 and -3 <= e <= 7)
    if strictly_inside:
        assert point_in_polygon(n, e, rect)
    if strictly_outside:
        assert not point_in_polygon(n, e, rect)


def test_point_in_concave_polygon() -> None:
    # an L: the notch (n 5..10, e 5..10) is outside
    ell = ((0.0, 0.0), (0.0, 10.0), (5.0, 10.0), (5.0, 5.0), (10.0, 5.0), (10.0, 0.0))
    assert point_in_polygon(2.0, 8.0, ell)
    assert point_in_polygon(8.0, 2.0, ell)
    assert not point_in_polygon(8.0, 8.0, ell)


def test_distance_to_polygon() -> None:
    sq = ((0.0, 0.0), (0.0, 10.0), (10.0, 10.0), (10.0, 0.0))
    assert distance_to_polygon_m(5.0, 5.0, sq) == 0.0
    assert distance_to_polygon_m(5.0, 13.0, sq) == pytest.approx(3.0)
    assert distance_to_polygon_m(13.0, 14.0, sq) == pytest.approx(5.0)  # corner: 3-4-5


def test_terrain_grid_is_bilinear_and_clamped() -> None:
    w = world_of(
        terrain={
            "kind": "grid",
            "origin_ne_m": [0.0, 0.0],
            "spacing_m": 10.0,
            "heights_m": [[0.0, 10.0], [20.0, 40.0]],  # row 0 is n = 0, row 1 is n = 10
        }
    )
    assert w.terrain_height_m(0.0, 0.0) == 0.0
    assert w.terrain_height_m(0.0, 10.0) == 10.0
    assert w.terrain_height_m(10.0, 0.0) == 20.0
    # centre: (0 + 10 + 20 + 40) / 4 = 17.5
    assert w.terrain_height_m(5.0, 5.0) == pytest.approx(17.5)
    # n = 2.5, e = 5: south edge 5, north edge 30 -> 5 + 0.25 * 25 = 11.25
    assert w.terrain_height_m(2.5, 5.0) == pytest.approx(11.25)
    assert w.terrain_height_m(-100.0, -100.0) == 0.0  # clamped to the south-west node
    assert w.terrain_height_m(100.0, 100.0) == 40.0


def test_flat_terrain_height() -> None:
    w = world_of(terrain={"kind": "flat", "height_m": 3.5})
    assert w.terrain_height_m(123.0, -45.0) == 3.5


# --- line of sight -------------------------------------------------------------------------


def test_wall_blocks_below_its_grazing_elevation_and_not_above() -> None:
    w = world_of(WALL)
    # from (0, 0) on the ground, the wall's near face is 10 m east and 20 m up: grazing
    # elevation atan(20 / 10) = 63.43 deg
    p = (0.0, 0.0, 0.0)
    east = math.radians(90.0)
    assert w.ray_obstruction(p, east, math.radians(60.0)) == LOS_BLOCKED
    assert w.ray_obstruction(p, east, math.radians(66.0)) == LOS_CLEAR
    # raising the antenna by 10 m lowers the grazing elevation to atan(10 / 10) = 45 deg
    assert w.ray_obstruction((0.0, 0.0, -10.0), east, math.radians(43.0)) == LOS_BLOCKED
    assert w.ray_obstruction((0.0, 0.0, -10.0), east, math.radians(47.0)) == LOS_CLEAR
    # west, away from the wall: clear even just above the horizon
    assert w.ray_obstruction(p, math.radians(270.0), math.radians(1.0)) == LOS_CLEAR
    # the wall ends at n = 50: toward az 45 deg the ray enters at e = 10 (n = 10) -> blocked
    # low; toward az 10 deg it would reach e = 10 only at n = 56.7 -> passes north of it
    assert w.ray_obstruction(p, math.radians(45.0), math.radians(20.0)) == LOS_BLOCKED
    assert w.ray_obstruction(p, math.radians(10.0), math.radians(5.0)) == LOS_CLEAR
    # above the top nothing can block
    assert w.ray_obstruction((0.0, 0.0, -20.5), east, math.radians(1.0)) == LOS_CLEAR
    # below the horizon is blocked (the Earth)
    assert w.ray_obstruction((0.0, 0.0, -100.0), east, -0.01) == LOS_BLOCKED


def test_canopy_attenuates_and_a_building_behind_it_blocks() -> None:
    trees = {"kind": "canopy", "height_m": 20.0, "polygon_ne_m": box(-50, 50, -20, -10)}
    w = world_of(WALL, trees)
    p = (0.0, 0.0, -2.0)
    assert w.ray_obstruction(p, math.radians(270.0), math.radians(30.0)) == LOS_ATTENUATED
    assert w.line_of_sight_blocked(p, math.radians(270.0), math.radians(30.0))
    assert w.ray_obstruction(p, math.radians(90.0), math.radians(30.0)) == LOS_BLOCKED


def test_a_receiver_inside_a_footprint_below_the_top_sees_nothing() -> None:
    w = world_of(WALL)
    for az_deg in range(0, 360, 30):
        assert w.line_of_sight_blocked((0.0, 15.0, -2.0), math.radians(az_deg), 1.5)


def test_terrain_ridge_blocks_low_satellites_to_the_north() -> None:
    # heights rise 0 -> 100 m between n = 100 and n = 200 and stay at 100 m
    flat, high = [0.0, 0.0, 0.0], [100.0, 100.0, 100.0]
    w = world_of(
        terrain={
            "kind": "grid",
            "origin_ne_m": [-100.0, -100.0],
            "spacing_m": 100.0,
            "heights_m": [flat, flat, flat, high, high],
        }
    )
    p = (0.0, 0.0, -1.0)
    # the deficit is largest at the crest n = 200: blocked iff 1 + 200 tan(el) < 100,
    # tan(el) < 0.495 -> el < 26.3 deg
    assert w.ray_obstruction(p, 0.0, math.radians(25.0)) == LOS_BLOCKED
    assert w.ray_obstruction(p, 0.0, math.radians(28.0)) == LOS_CLEAR
    assert w.ray_obstruction(p, math.pi, math.radians(5.0)) == LOS_CLEAR  # south: flat


positions = st.tuples(st.floats(-150, 150), st.floats(-150, 150), st.floats(-60, -0.5))


@settings(max_examples=300, deadline=None)
@given(positions, st.floats(0, 2 * math.pi), st.floats(0.02, 1.55), st.floats(0.02, 1.55))
def test_obstruction_never_decreases_as_the_satellite_sinks(
    p: tuple[float, float, float], az: float, el1: float, el2: float
) -> None:
    # a lower ray lies below a higher one at every horizontal distance: whatever the higher
    # one passes through, the lower one passes through too
    w = URBAN_WORLD
    lo, hi = min(el1, el2), max(el1, el2)
    assert w.ray_obstruction(p, az, lo) >= w.ray_obstruction(p, az, hi)


@settings(max_examples=300, deadline=None)
@given(positions, st.floats(0, 2 * math.pi), st.floats(0.05, 1.5))
def test_a_sampled_ray_inside_a_building_means_blocked(
    p: tuple[float, float, float], az: float, el: float
) -> None:
    # brute force: step along the ray every 0.5 m until it is above the highest obstacle
    w = URBAN_WORLD
    n0, e0, d0 = p
    up0 = -d0
    buildings = [o for o in w.scenario.obstacles if o.kind != "canopy"]
    top = max(o.height_m for o in buildings)
    sampled_hit = False
    s = 0.0
    while up0 + s * math.tan(el) < top:
        n, e, up = n0 + s * math.cos(az), e0 + s * math.sin(az), up0 + s * math.tan(el)
        if any(up < o.height_m and point_in_polygon(n, e, o.polygon_ne_m) for o in buildings):
            sampled_hit = True
            break
        s += 0.5
    if sampled_hit:
        assert w.ray_obstruction(p, az, el) == LOS_BLOCKED


URBAN_WORLD = World(load_scenario("urban"))  # buildings to test rays against


def test_line_of_sight_is_fast() -> None:
    w = URBAN_WORLD
    rays = [
        ((n, e, -2.0), math.radians(az), math.radians(el))
        for n in range(-200, 201, 50)
        for e in range(-200, 201, 50)
        for az in range(0, 360, 45)
        for el in (12, 30, 60)
    ]
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for p, az, el in rays:
            w.ray_obstruction(p, az, el)
        best = min(best, (time.perf_counter() - t0) / len(rays))
    # brief: <= ~20 us per ray with ~10 obstacles (measured ~3 us on the 2-core machine)
    assert best < 20e-6


# --- areas and multipath -------------------------------------------------------------------


def test_areas_at_points() -> None:
    s = scenario_from_mapping(base_mapping())
    w = World(s)
    assert w.degraded_area_at(-5.0, -5.0) is s.degraded_areas[0]
    assert w.degraded_area_at(5.0, 5.0) is None
    # circle of radius 20 about (100, 100): (112, 116) is 20 m away (12-16-20), (113, 116) not
    assert w.no_fly_zone_at(112.0, 116.0) is s.no_fly_zones[0]
    assert w.no_fly_zone_at(113.0, 116.0) is None
    assert w.surface_height_m(5.0, 5.0) == 10.0  # on the building's roof
    assert w.surface_height_m(-5.0, -5.0) == 0.0


def test_multipath_exposure_decays_with_distance_and_ends_above_the_roof() -> None:
    w = world_of(WALL)
    assert w.multipath_exposure((0.0, 10.0, -2.0), 10.0) == pytest.approx(1.0)
    # 10 m from the face with a 10 m decay: exp(-1) = 0.368
    assert w.multipath_exposure((0.0, 0.0, -2.0), 10.0) == pytest.approx(math.exp(-1.0))
    assert w.multipath_exposure((0.0, 0.0, -25.0), 10.0) == 0.0  # above the 20 m top
    assert w.multipath_exposure((0.0, -200.0, -2.0), 10.0) == 0.0  # beyond 5 decays


# --- shipped scenarios by name, the default world, the receiver key --------------------------

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "sim" / "scenarios"


def test_the_default_world_is_an_open_field_with_no_obstacles_near_home() -> None:
    s = default_scenario()
    assert s == load_scenario(SCENARIO_DIR / "open_field.toml")
    assert s.home == PX4_SITL_HOME
    assert s.obstacles == () and s.degraded_areas == () and s.no_fly_zones == ()
    assert s.gnss_constellations == ("gps", "galileo", "glonass", "beidou")
    w = World(s)
    # MAVSDK's do_orbit.py: a 10 m orbit 10 m up about a point ~55 m north-west of home;
    # nothing within 500 m blocks a satellite above the 10 degree mask, even on the ground
    for n in range(-500, 501, 50):
        for e in range(-500, 501, 50):
            for az_deg in range(0, 360, 45):
                assert w.ray_obstruction((n, e, 0.0), math.radians(az_deg), 0.18) == LOS_CLEAR
            assert w.multipath_exposure((n, e, -2.0), 10.0) == 0.0


def test_shipped_scenarios_are_selectable_by_name_equal_to_their_files() -> None:
    assert shipped_scenario_names() == ("fire_survey", "open_field", "urban")
    for name in shipped_scenario_names():
        assert resolve_scenario(name) == SCENARIO_DIR / f"{name}.toml"
        assert load_scenario(name) == load_scenario(SCENARIO_DIR / f"{name}.toml")
    urban = load_scenario("urban")
    assert {o.name for o in urban.obstacles} >= {"tower", "lab", "canyon west block"}
    assert urban.gnss_constellations == ("gps",)  # behaves as the old default did


def test_a_bad_scenario_name_lists_the_shipped_names(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("suburb")
    msg = str(info.value)
    assert "'suburb'" in msg and "fire_survey, open_field, urban" in msg
    assert "\n" not in msg
    # a path (a directory part or a suffix) is read as a file and its own error reported
    with pytest.raises(ScenarioError, match="No such file"):
        load_scenario(tmp_path / "urban")
    with pytest.raises(ScenarioError, match="No such file"):
        load_scenario("urban.toml")
    # an existing file wins over a shipped name
    own = tmp_path / "urban"
    own.write_text('name = "mine"\n[home]\nlat_deg = 1.0\nlon_deg = 2.0\nalt_m = 3.0\n')
    assert load_scenario(own).name == "mine"


def test_the_gnss_table_chooses_the_receivers_constellations() -> None:
    home = {"lat_deg": 47.0, "lon_deg": 8.0, "alt_m": 400.0}
    assert scenario_from_mapping({"home": home}).gnss_constellations == (
        "gps", "galileo", "glonass", "beidou"
    )  # fmt: skip
    gps = scenario_from_mapping({"home": home, "gnss": {"constellations": ["gps"]}})
    assert gps.gnss_constellations == ("gps",)
    two = scenario_from_mapping({"home": home, "gnss": {"constellations": ["beidou", "gps"]}})
    assert two.gnss_constellations == ("gps", "beidou")  # in GNSS_SYSTEMS order
    for bad, what in (
        ([], "non-empty"),
        (["gps", "qzss"], "'qzss' is not one of"),
        (["gps", "gps"], "twice"),
        ("gps", "non-empty list"),
    ):
        with pytest.raises(ScenarioError, match=rf"gnss\.constellations: .*{what}"):
            scenario_from_mapping({"home": home, "gnss": {"constellations": bad}})
    with pytest.raises(ScenarioError, match=r"gnss\.receiver: unknown field"):
        scenario_from_mapping({"home": home, "gnss": {"receiver": "m9"}})

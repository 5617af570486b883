"""``hexsitl plan survey``: arguments, the .plan it writes, the picture, its errors."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pytest

from autopilot.lib.config_error import ConfigError
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.mission_validation import ACCEPTED, validate_item, validate_plan
from autopilot.navigation.zones import zones_from_fence_items, zones_from_scenario
from autopilot.sitl.qgc_plan import load_plan
from autopilot.tools import survey_patterns as sp
from autopilot.tools import survey_tool
from sim.world import load_scenario

RECT = "--polygon=0,0;200,0;200,100;0,100"
HOSPITAL = "--polygon=-350,150;-350,400;-150,400;-150,150"
"""Overlaps the urban scenario's hospital helipad no-fly zone (centre -250, 250; r 60 m)."""


def _args(*argv: str) -> argparse.Namespace:
    """The tool's options over the urban scenario (its zones and areas) unless argv names
    another (the last --scenario wins)."""
    p = argparse.ArgumentParser()
    survey_tool.add_arguments(p)
    return p.parse_args(["--scenario", "urban", *argv])


def _same(a: MissionItem, b: MissionItem) -> bool:
    fa = (a.param1, a.param2, a.param3, a.param4, a.z)
    fb = (b.param1, b.param2, b.param3, b.param4, b.z)
    floats_equal = all(
        x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(fa, fb, strict=True)
    )
    ints = (a.seq, a.frame, a.command, a.current, a.autocontinue, a.x, a.y, a.mission_type)
    return floats_equal and ints == (
        b.seq,
        b.frame,
        b.command,
        b.current,
        b.autocontinue,
        b.x,
        b.y,
        b.mission_type,
    )


def _mission_ne(plan: survey_tool.SurveyPlan) -> list[tuple[float, float]]:
    """Waypoint positions of the written mission, back in metres about home."""
    return [
        plan.home.to_ned(it.lat_deg, it.lon_deg, plan.home.alt_m)[:2]
        for it in plan.items
        if it.command in (sp.NAV_TAKEOFF, sp.NAV_WAYPOINT)
    ]


def test_lawnmower_plan_round_trips_through_qgc_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, img = tmp_path / "s.plan", tmp_path / "s.png"
    rc = survey_tool.run(
        _args(
            "--pattern",
            "lawnmower",
            RECT,
            "--alt",
            "50",
            "--hfov-deg",
            "45",
            "--overlap",
            "0.2",
            "--out",
            str(out),
            "--image",
            str(img),
        )
    )
    assert rc == 0
    plan = survey_tool.plan_survey(_args("--pattern", "lawnmower", RECT, "--alt", "50"))
    loaded = load_plan(out)
    mission = loaded[MISSION_TYPE_MISSION]
    assert len(mission) == len(plan.items)
    assert all(_same(a, b) for a, b in zip(mission, plan.items, strict=True))
    assert validate_plan(MISSION_TYPE_MISSION, mission) == (ACCEPTED, "")
    # the scenario's no-fly zone travels with the plan as an exclusion circle
    fence = zones_from_fence_items(loaded[MISSION_TYPE_FENCE], plan.home)
    assert [(z.inclusion, round(z.circle_radius_m)) for z in fence] == [(False, 60)]
    assert img.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    # 3 lines: 666.27 m of pattern, plus home (0,0) -> (0, 16.863) and (200, 83.137) -> home
    # = 16.863 + hypot(200, 83.137) = 16.863 + 216.591; total 899.73 m
    assert "path length 900 m" in text
    assert "planned coverage 100.0 %" in text
    assert "3 lines 33.14 m apart" in text


def test_json_summary_for_scripts(capsys: pytest.CaptureFixture[str]) -> None:
    rc = survey_tool.run(_args("--pattern", "lawnmower", RECT, "--alt", "50", "--json"))
    assert rc == 0
    got = json.loads(capsys.readouterr().out)  # one JSON object, no table
    # the same figures as the table of test_lawnmower_plan_round_trips_through_qgc_plan:
    # swath 2 x 50 x tan(22.5°) = 41.421 m, spacing 0.8 x 41.421 = 33.137 m, 3 lines
    assert (got["pattern"], got["lines"]) == ("lawnmower", 3)
    assert got["swath_width_m"] == pytest.approx(41.421, abs=1e-3)
    assert got["line_spacing_m"] == pytest.approx(33.137, abs=1e-3)
    assert got["path_length_m"] == pytest.approx(899.73, abs=0.05)
    assert got["coverage_fraction"] == pytest.approx(1.0, abs=1e-6)
    assert got["home"] == [47.397742, 8.545594, 488.0]
    assert got["items"] == len(survey_tool.plan_survey(_args("--pattern", "lawnmower", RECT,
                                                             "--alt", "50")).items)  # fmt: skip


def test_no_zones_ignores_the_scenarios_no_fly_zones() -> None:
    # HOSPITAL overlaps the default world's helipad zone: routed around it, or not at all
    with_zones = survey_tool.plan_survey(_args("--pattern", "lawnmower", HOSPITAL, "--alt", "50"))
    without = survey_tool.plan_survey(
        _args("--pattern", "lawnmower", HOSPITAL, "--alt", "50", "--no-zones")
    )
    assert len(with_zones.zones) > 0 and without.zones == ()
    assert without.coverage_fraction == pytest.approx(1.0, abs=1e-6)
    assert with_zones.coverage_fraction is not None and with_zones.coverage_fraction < 1.0


def test_camera_trigger_distance_from_along_track_fov() -> None:
    # along-track footprint 2 * 50 * tan(18°) = 32.492 m; 50 % front overlap -> 16.25 m
    plan = survey_tool.plan_survey(_args("--pattern", "lawnmower", RECT, "--alt", "50"))
    trig = [it for it in plan.items if it.command == sp.DO_SET_CAM_TRIGG_DIST]
    assert [t.param1 for t in trig] == [16.25, 0.0]


def test_flight_time_hand_computed() -> None:
    # take-off 30 m at 1.5 m/s = 20 s; legs 100 m and 50 m at 5 m/s = 30 s; RTL: climb to 60 m
    # at 3 m/s = 10 s, home hypot(100, 50) = 111.803 m at 5 m/s = 22.361 s, descend 60 m at
    # 1.5 m/s = 40 s; total 122.361 s
    pts = [(0.0, 0.0), (100.0, 0.0), (100.0, 50.0), (0.0, 0.0)]
    t = survey_tool.flight_time_s(pts, 30.0, 5.0, 3.0, 1.5, takeoff_m_s=1.5, rtl_alt_m=60.0)
    assert t == pytest.approx(122.361, abs=1e-3)
    # above the RTL altitude there is no climb: 20 + 30 + 22.361 + 30 / 1.5 = 92.361 s
    assert survey_tool.flight_time_s(pts, 30.0, 5.0, 3.0, 1.5, takeoff_m_s=1.5) == pytest.approx(
        92.361, abs=1e-3
    )


def test_survey_next_to_the_hospital_never_enters_the_no_fly_zone() -> None:
    plan = survey_tool.plan_survey(_args("--pattern", "lawnmower", HOSPITAL, "--alt", "50"))
    zones = zones_from_scenario(load_scenario("urban"))
    path = [(0.0, 0.0), *_mission_ne(plan), (0.0, 0.0)]
    assert sp.legs_entering(path, zones) == ()
    assert plan.blocked_legs == ()
    assert plan.coverage_fraction is not None and plan.coverage_fraction > 0.97


def test_transit_through_a_zone_is_routed_around_it() -> None:
    # a square search whose datum lies beyond the helipad, seen from home: the straight
    # transit (0,0) -> (-400, 400) would cross the zone; the mission must bend around it
    plan = survey_tool.plan_survey(
        _args(
            "--pattern", "expanding-square", "--center=-400,400", "--spacing", "20", "--legs", "4"
        )
    )
    zones = zones_from_scenario(load_scenario("urban"))
    assert sp.legs_entering([(0.0, 0.0), (-400.0, 400.0)], zones) == (0,)
    path = [(0.0, 0.0), *_mission_ne(plan), (0.0, 0.0)]
    assert sp.legs_entering(path, zones) == ()
    assert len(plan.mission_ne) > 5  # detour points inserted on the way out and back


def test_perimeter_with_roi_and_yaw(tmp_path: Path) -> None:
    fire = "--detections=100,100;120,140;90,150"
    roi = survey_tool.plan_survey(_args("--pattern", "perimeter", fire, "--pointing", "roi"))
    cmds = [it.command for it in roi.items]
    assert cmds.count(sp.DO_SET_ROI_LOCATION) == 1 and cmds.count(sp.DO_SET_ROI_NONE) == 1
    yaw = survey_tool.plan_survey(
        _args("--pattern", "perimeter", fire, "--standoff", "30", "--alt", "30")
    )
    # camera pitched at the edge: -atan(30 / 30) = -45°
    assert [it.param1 for it in yaw.items if it.command == sp.DO_GIMBAL_MANAGER_PITCHYAW] == [-45.0]
    wp_yaw = [it.param4 for it in yaw.items if it.command == sp.NAV_WAYPOINT]
    assert all(math.isfinite(y) for y in wp_yaw)
    assert all(validate_item(it) == ACCEPTED for it in yaw.items)
    survey_tool.write_pattern_png(yaw, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 10_000


@pytest.mark.parametrize("pattern", ["helix", "expanding-helix"])
def test_helix_missions_validate(pattern: str) -> None:
    plan = survey_tool.plan_survey(
        _args(
            "--pattern", pattern, "--center", "20,20", "--alt", "10", "--turns", "2", "--climb", "3"
        )
    )
    wps = [it for it in plan.items if it.command == sp.NAV_WAYPOINT]
    assert len(wps) == 25
    assert wps[-1].z == pytest.approx(16.0)  # 10 m + 2 turns x 3 m
    # waypoints 30° apart on a 3 m circle are 1.55 m apart: acceptance 0.4 x 1.553 = 0.62 m
    assert wps[0].param2 == pytest.approx(0.62)
    assert validate_plan(MISSION_TYPE_MISSION, plan.items) == (ACCEPTED, "")


def test_area_from_a_fuel_area_of_the_fire_scenario() -> None:
    scenario = Path(__file__).parents[2] / "sim" / "scenarios" / "fire_survey.toml"
    if not scenario.is_file():
        pytest.skip("no fire scenario in this tree")
    plan = survey_tool.plan_survey(
        _args(
            "--pattern", "lawnmower", "--scenario", str(scenario), "--area-from-scenario", "scrub"
        )
    )
    assert plan.requested_area is not None and plan.requested_area.area == pytest.approx(39_700.0)
    assert plan.coverage_fraction is not None and plan.coverage_fraction > 0.95


def test_area_from_scenario() -> None:
    plan = survey_tool.plan_survey(
        _args("--pattern", "lawnmower", "--area-from-scenario", "radio mast interference")
    )
    assert plan.requested_area is not None and plan.requested_area.area == pytest.approx(15000.0)


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--pattern", "lawnmower"], "--polygon"),
        (["--pattern", "lawnmower", "--polygon", "0,0;10,0"], "--polygon"),
        (["--pattern", "lawnmower", "--polygon", "0,0;1x,0;5,5"], "--polygon"),
        (["--pattern", "lawnmower", "--polygon=0,0;10,10;10,0;0,10"], "--polygon"),
        (["--pattern", "lawnmower", RECT, "--alt", "0"], "--alt"),
        (["--pattern", "lawnmower", RECT, "--overlap", "1"], "--overlap"),
        (["--pattern", "lawnmower", RECT, "--hfov-deg", "200"], "--hfov-deg"),
        (["--pattern", "lawnmower", RECT, "--speed", "80"], "--speed"),
        (["--pattern", "lawnmower", "--area-from-scenario", "nowhere"], "--area-from-scenario"),
        (
            ["--pattern", "lawnmower", RECT, "--polygon-latlon", "47.39,8.54;47.4,8.54;47.4,8.55"],
            "--polygon",
        ),
        (["--pattern", "lawnmower", "--polygon-latlon", "95,8;47,8;47,9"], "--polygon-latlon"),
        (["--pattern", "expanding-square", "--center", "3"], "--center"),
        (["--pattern", "expanding-square", "--legs", "0"], "--legs"),
        (["--pattern", "perimeter"], "--polygon"),
        (["--pattern", "perimeter", "--detections", "5,5", "--fire-buffer", "0"], "--detections"),
        (["--pattern", "helix", "--radius", "-1"], "--radius"),
        (["--pattern", "helix", "--scenario", "/nonexistent.toml"], "--scenario"),
        (["--pattern", "helix", "--scenario", "suburb"], "--scenario"),
        (["--pattern", "lawnmower", "--polygon=-250,250;-249,250;-249,251"], "--pattern"),
    ],
)
def test_bad_input_names_the_flag(argv: list[str], flag: str) -> None:
    with pytest.raises(ConfigError) as exc:
        survey_tool.plan_survey(_args(*argv))
    assert str(exc.value).startswith(flag)


def test_a_half_square_km_survey_beside_a_zone_is_accepted_by_the_vehicle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 700 m x 700 m over the fire scenario, whose farmstead no-fly zone (r 50 m at 300, 300)
    # sits inside the area: the pattern's own detours left a leg within the acceptance
    # radius of the zone, which the vehicle's upload check refused; the tool now routes it
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig
    from sim.world import load_scenario

    out = tmp_path / "big.plan"
    scenario = "sim/scenarios/fire_survey.toml"
    rc = survey_tool.run(_args("--pattern", "lawnmower", "--scenario", scenario,
                               "--polygon=100,-350;100,350;800,350;800,-350", "--alt", "80",
                               "--speed", "10", "--out", str(out)))  # fmt: skip
    assert rc == 0
    v = Vehicle(VehicleConfig(scenario=load_scenario(scenario)))
    v.preload_plan(out)  # raises PlanError naming the item if the vehicle refuses it
    assert len(v.uploaded_mission) > 30
    capsys.readouterr()

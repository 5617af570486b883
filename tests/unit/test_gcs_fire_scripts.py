"""The fire scripts without a vehicle: the report parser, the merged detection table, the
survey plan, the command lines and the "no vehicle" exit.

Flights against the real vehicle are tests/integration/test_fire_scripts.py.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.lib.geodesy import PX4_SITL_HOME, GeoOrigin
from autopilot.tools.demo import free_udp_port
from gcs_scripts import fire_survey, fire_track, monitor, survey_plan
from gcs_scripts.fire_reports import (
    DetectionLog,
    FireText,
    FireUrl,
    MergeText,
    distance_m,
    format_panel,
    format_table,
    offset_ne_m,
    parse_fire_text,
    parse_fire_url,
    parse_merge_text,
    parse_photo_url,
    write_csv,
)
from gcs_scripts.plan_file import load_plan
from sim.thermal_camera import ThermalCameraParams

HOME = PX4_SITL_HOME
GCS_HOME = survey_plan.Home(HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
"""The same home as the script learns it from HOME_POSITION."""
_CAM = ThermalCameraParams()
THERMAL = survey_plan.CameraFov(_CAM.hfov_rad, _CAM.vfov_rad)
"""The simulated thermal camera's field of view (45° x 35°)."""
# WGS-84 metres per degree at 47.397742° (see test_gcs_scripts_cli.py for the arithmetic)
M_PER_DEG_N = 111_178.0
M_PER_DEG_E = 75_499.0
AREA = "125,-400;125,-200;275,-200;275,-400"  # 200 m E-W x 150 m N-S around (200, -300)


# --- STATUSTEXT and file_url parsing ------------------------------------------------------


def test_fire_text_as_the_vehicle_writes_it() -> None:
    # autopilot/sitl/vehicle.py: f"Fire {id} at {lat:.6f}, {lon:.6f} ({conf:.0%})"
    assert parse_fire_text("Fire 12 at 47.399638, 8.541701 (57%)") == FireText(
        12, 47.399638, 8.541701, 0.57
    )
    assert parse_fire_text("Fire 3 at -33.868820, -151.209296 (100%)") == FireText(
        3, -33.86882, -151.209296, 1.0
    )


@pytest.mark.parametrize(
    "text",
    [
        "Armed by external command",
        "Fire at 47.4, 8.5 (50%)",  # no track number
        "Fire 1 at 47.4 8.5 (50%)",  # no comma
        "Fire 1 at 47.4, 8.5",  # no confidence
        "Fire 1 at 95.0, 8.5 (50%)",  # latitude out of range
        "Fire 1 at 47.4, 190.0 (50%)",  # longitude out of range
        "Wildfire 1 at 47.4, 8.5 (50%)",
        "",
    ],
)
def test_other_texts_are_not_fires(text: str) -> None:
    assert parse_fire_text(text) is None


@given(
    track=st.integers(0, 10**6),
    lat=st.floats(-90.0, 90.0),
    lon=st.floats(-180.0, 180.0),
    conf=st.floats(0.0, 1.0),
)
def test_fire_text_round_trip(track: int, lat: float, lon: float, conf: float) -> None:
    got = parse_fire_text(f"Fire {track} at {lat:.6f}, {lon:.6f} ({conf:.0%})")
    assert got is not None
    assert got.track_id == track
    assert got.lat_deg == pytest.approx(lat, abs=5e-7)  # printed with 6 decimals
    assert got.lon_deg == pytest.approx(lon, abs=5e-7)
    assert got.confidence == pytest.approx(conf, abs=0.005 + 1e-9)  # whole percent


@given(st.text())
def test_peer_text_never_raises(text: str) -> None:
    parse_fire_text(text)
    parse_fire_url(text)
    parse_photo_url(text)
    DetectionLog().add_capture(47.0, 8.0, text, 0.0)


def test_fire_url_fields() -> None:
    assert parse_fire_url("hexsitl://fire/4?conf=0.93&temp_k=612.5&new=1&n=7") == FireUrl(
        4, 0.93, 612.5, True, 7
    )
    # percent confidence is read as a fraction; missing fields are NaN / 0 / not new
    got = parse_fire_url("hexsitl://fire/9?conf=87")
    assert got is not None
    assert (got.track_id, got.confidence, got.new, got.count) == (9, 0.87, False, 0)
    assert math.isnan(got.temperature_k)


@pytest.mark.parametrize(
    "url",
    [
        "hexsitl://photo/3",
        "file://fire/3?conf=0.5",
        "hexsitl://fire/x?conf=0.5",
        "hexsitl://fire/?conf=0.5",
        "",
        "http://[::1",  # urlsplit raises ValueError on this
    ],
)
def test_not_fire_urls(url: str) -> None:
    assert parse_fire_url(url) is None


def test_photo_urls() -> None:
    assert parse_photo_url("hexsitl://photo/12") == 12
    assert parse_photo_url("hexsitl://fire/12?conf=1") is None
    assert parse_photo_url("hexsitl://photo/twelve") is None


def test_distance_and_offset_hand_computed() -> None:
    # 0.001° north = 111.18 m; 0.001° east = 75.50 m; diagonal hypot = 134.39 m
    assert distance_m(HOME.lat_deg, HOME.lon_deg, HOME.lat_deg + 0.001, HOME.lon_deg) == (
        pytest.approx(111.18, abs=0.05)
    )
    n, e = offset_ne_m(HOME.lat_deg, HOME.lon_deg, HOME.lat_deg + 0.001, HOME.lon_deg - 0.001)
    assert (n, e) == (pytest.approx(111.18, abs=0.05), pytest.approx(-75.50, abs=0.05))
    assert distance_m(
        HOME.lat_deg, HOME.lon_deg, HOME.lat_deg + 0.001, HOME.lon_deg + 0.001
    ) == pytest.approx(134.39, abs=0.05)


@given(
    lat=st.floats(-80.0, 80.0),
    lon=st.floats(-179.0, 179.0),
    dn=st.floats(-0.02, 0.02),
    de=st.floats(-0.02, 0.02),
)
def test_offset_agrees_with_the_simulators_geodesy(
    lat: float, lon: float, dn: float, de: float
) -> None:
    n, e, _ = GeoOrigin(lat, lon, 0.0).to_ned(lat + dn, lon + de, 0.0)
    assert offset_ne_m(lat, lon, lat + dn, lon + de) == (
        pytest.approx(n, abs=1e-6),
        pytest.approx(e, abs=1e-6),
    )


# --- the merged detection log -------------------------------------------------------------


def test_text_and_camera_reports_merge_into_one_track() -> None:
    log = DetectionLog()
    assert log.add_text("Armed by external command", 1.0) is None
    rec = log.add_text("Fire 2 at 47.399600, 8.541900 (60%)", 40.0)
    assert rec is not None and (rec.count, rec.reports) == (1, 1)
    assert log.add_capture(47.3997, 8.5420, "hexsitl://fire/2?conf=0.9&temp_k=640&new=0&n=5", 45)
    assert log.add_capture(47.3977, 8.5456, "hexsitl://photo/1", 46.0) is False
    assert log.add_capture(47.3977, 8.5456, "hexsitl://photo/2", 47.0) is False
    (only,) = log.records
    assert (only.track_id, only.lat_deg, only.lon_deg) == (2, 47.3997, 8.5420)  # latest position
    assert (only.confidence, only.count, only.temperature_k, only.reports) == (0.9, 5, 640.0, 2)
    assert (only.first_seen_s, only.last_seen_s) == (40.0, 45.0)
    assert log.photos == 2
    # a later, lower confidence report keeps the best one; an earlier time moves first seen
    log.add_capture(47.3998, 8.5421, "hexsitl://fire/2?conf=0.5&n=6", 30.0)
    assert (only.confidence, only.count, only.first_seen_s) == (0.9, 6, 30.0)
    log.add_text("Fire 7 at 47.399000, 8.543000 (80%)", 50.0)
    assert [r.track_id for r in log.records] == [2, 7]
    assert log.latest is not None and log.latest.track_id == 7


def test_a_merge_replaces_the_merged_ids_row_and_an_update_moves_the_row() -> None:
    log = DetectionLog()
    log.add_text("Fire 4 at 47.399800, 8.542400 (100%)", 140.0)
    log.add_text("Fire 8 at 47.399600, 8.541700 (90%)", 179.0)
    log.add_capture(47.3996, 8.5417, "hexsitl://fire/8?conf=0.9&temp_k=700&new=1&n=3", 179.0)
    assert [r.track_id for r in log.records] == [4, 8]
    # the camera's merge report: 8 is now 4, at 4's new position
    assert log.add_capture(
        47.3997, 8.5420, "hexsitl://fire/4?conf=1.00&temp_k=773&new=0&n=150&unc_m=9.5&merged=8", 180
    )
    (only,) = log.records
    assert (only.track_id, only.lat_deg, only.lon_deg) == (4, 47.3997, 8.5420)
    assert (only.merged_ids, only.first_seen_s, only.reports, only.count) == ((8,), 140.0, 4, 150)
    assert only.uncertainty_m == 9.5
    # the STATUSTEXT of the same merge, and a late report under the old id, land on row 4
    rec = log.add_text("Fire 8 is Fire 4 at 47.399710, 8.542010", 180.5)
    assert rec is only and (only.lat_deg, only.lon_deg) == (47.39971, 8.54201)
    log.add_capture(47.3995, 8.5419, "hexsitl://fire/8?conf=0.9&n=4", 181.0)
    assert [r.track_id for r in log.records] == [4] and log.resolve(8) == 4
    assert (only.lat_deg, only.lon_deg) == (47.3995, 8.5419)  # an update moves the row
    # a merge text heard before anything else about the survivor creates its row
    log2 = DetectionLog()
    log2.add_text("Fire 2 at 47.399000, 8.543000 (80%)", 10.0)
    log2.add_text("Fire 2, 3 is Fire 1 at 47.399100, 8.543100", 12.0)
    assert [(r.track_id, r.merged_ids) for r in log2.records] == [(1, (2, 3))]
    assert log2.records[0].confidence == 0.8  # the merged row's confidence carries over


def test_merge_texts_and_urls_parse() -> None:
    got = parse_merge_text("Fire 6,8 is Fire 4 at 47.399823, 8.542395")
    assert got == MergeText(4, (6, 8), 47.399823, 8.542395)
    assert parse_merge_text("Fire 4 at 47.399823, 8.542395 (100%)") is None
    assert parse_merge_text("Fire x is Fire 4 at 47.3, 8.5") is None
    assert parse_fire_text("Fire 8 is Fire 4 at 47.399823, 8.542395") is None
    u = parse_fire_url("hexsitl://fire/4?conf=1&n=9&unc_m=2.5&merged=6,8")
    assert u is not None and (u.merged_ids, u.uncertainty_m) == ((6, 8), 2.5)
    u2 = parse_fire_url("hexsitl://fire/4?conf=1&merged=6,x")
    assert u2 is not None and u2.merged_ids == ()


def test_nearest_track() -> None:
    log = DetectionLog()
    assert log.nearest(HOME.lat_deg, HOME.lon_deg) is None
    log.add_text(f"Fire 1 at {HOME.lat_deg + 0.001:.6f}, {HOME.lon_deg:.6f} (90%)", 1.0)
    log.add_text(f"Fire 2 at {HOME.lat_deg:.6f}, {HOME.lon_deg + 0.001:.6f} (90%)", 2.0)
    got = log.nearest(HOME.lat_deg, HOME.lon_deg)
    assert got is not None
    assert got[0].track_id == 2 and got[1] == pytest.approx(75.50, abs=0.05)  # 0.001° east


def test_table_csv_and_panel(tmp_path: Path) -> None:
    log = DetectionLog()
    assert format_table(log.records) == ["no fire detected"]
    log.add_text("Fire 3 at 47.399638, 8.541701 (57%)", 162.7)
    table = format_table(log.records)
    assert table[0].split()[:3] == ["track", "lat", "deg"]
    assert table[1].split() == ["3", "47.3996380", "8.5417010", "162.7", "57", "1", "-"]
    path = tmp_path / "d.csv"
    write_csv(path, log.records)
    with path.open() as f:
        (row,) = list(csv.DictReader(f))
    assert row == {
        "track_id": "3", "lat_deg": "47.3996380", "lon_deg": "8.5417010",
        "first_seen_s": "162.70", "last_seen_s": "162.70", "confidence": "0.570",
        "count": "1", "temperature_k": "", "reports": "1",
    }  # fmt: skip
    # vehicle 0.001° south of the fire: 111 m away; report 10 s old
    panel = format_panel(log.records, 4, 47.398638, 8.541701, 172.7)
    assert panel[0] == "fires     1 track(s), 4 photo(s)"
    assert "fire 3   47.3996380 8.5417010  conf 57%  n 1  temp - K  111 m away" in panel[1]
    assert panel[1].endswith("seen 10 s ago")
    assert format_panel([], 0, math.nan, math.nan) == ["fires     none reported, 0 photo(s)"]


def test_monitor_snapshot_shows_the_detections_panel() -> None:
    log = DetectionLog()
    log.add_text("Fire 1 at 47.399638, 8.541701 (90%)", 100.0)
    snap = monitor.Snapshot(lat_deg=47.399638, lon_deg=8.541701, fires=tuple(log.records))
    text = monitor.format_snapshot(snap)
    assert "fires     1 track(s), 0 photo(s)" in text
    assert "conf 90%  n 1  temp - K  0 m away  seen - s ago" in text  # no vehicle clock yet
    assert "fires     none reported" in monitor.format_snapshot(monitor.Snapshot())


# --- survey planning ----------------------------------------------------------------------


def test_thermal_swath_and_trigger_distance() -> None:
    # hfov 45°: 2 x 40 x tan(22.5°) = 80 x 0.41421 = 33.137 m
    assert survey_plan.swath_width_m(40.0, THERMAL) == pytest.approx(33.137, abs=1e-3)
    # vfov 35°: 2 x 40 x tan(17.5°) = 80 x 0.31530 = 25.224 m, half of it (50 % overlap)
    assert survey_plan.trigger_distance_m(40.0, THERMAL) == pytest.approx(12.61, abs=0.005)


def test_field_of_view_from_camera_information() -> None:
    # the vehicle's CAMERA_INFORMATION (tests/protocol/test_camera_component.py): sensor
    # 10.88 x 8.704 mm, focal 13.133 mm; hfov = 2 atan(5.44 / 13.133) = 2 x 22.50° = 45.0°,
    # vfov = 2 atan(4.352 / 13.133) = 2 atan(0.33138) = 2 x 18.335° = 36.67°
    fov = survey_plan.CameraFov.from_information(13.133, 10.88, 8.704)
    assert fov is not None
    assert math.degrees(fov.hfov_rad) == pytest.approx(45.0, abs=0.01)
    assert math.degrees(fov.vfov_rad) == pytest.approx(36.67, abs=0.01)
    # photos every 2 x 40 x 0.33138 x (1 - 0.5) = 13.26 m (13.255 before rounding)
    assert survey_plan.trigger_distance_m(40.0, fov) == pytest.approx(13.26, abs=0.006)
    # a camera without optics data sends zeros: no field of view, the tool's default
    assert survey_plan.CameraFov.from_information(0.0, 10.88, 8.704) is None
    assert survey_plan.CameraFov.from_information(13.1, math.nan, 8.7) is None


def _opts(*args: str) -> fire_survey.SurveyOptions:
    return fire_survey.options_from_args(fire_survey.build_parser().parse_args(list(args)))


def test_survey_mission_over_the_ignition() -> None:
    opts = _opts("--area", AREA, "--alt", "40", "--speed", "8")
    lm = survey_plan.make_plan(opts.request, GCS_HOME, THERMAL)  # runs `hexsitl plan survey`
    items = lm.items
    # 150 m across, swath 33.137, spacing 0.8 x 33.137 = 26.51:
    # n = ceil((150 - 33.137) / 26.51) + 1 = ceil(4.41) + 1 = 6 lines of 200 m
    assert lm.lines == 6
    assert lm.line_spacing_m == pytest.approx(26.51, abs=0.01)
    assert lm.swath_width_m == pytest.approx(33.137, abs=1e-3)
    assert lm.coverage_fraction == pytest.approx(1.0, abs=1e-6)
    cmds = [it.command for it in items]
    # take-off, speed, gimbal nadir, first waypoint, photos every 12.61 m, 11 waypoints,
    # photos off, RTL
    assert cmds == [22, 178, 1000, 16, 206] + [16] * 11 + [206, 20]
    assert (items[1].param2, items[2].param1, items[4].param1) == (8.0, -90.0, 12.61)
    wps = [it for it in items if it.command == 16]
    assert all(it.z == 40.0 for it in wps)
    n = [(it.x * 1e-7 - HOME.lat_deg) * M_PER_DEG_N for it in wps]
    e = [(it.y * 1e-7 - HOME.lon_deg) * M_PER_DEG_E for it in wps]
    # lines run east-west (the 150 m north-south side is the narrow one), centred on
    # n = 200 at the spacing: 200 -/+ 2.5 x 26.51 = 133.73 / 266.27
    assert (min(n), max(n)) == (pytest.approx(133.73, abs=0.1), pytest.approx(266.27, abs=0.1))
    assert (min(e), max(e)) == (pytest.approx(-400.0, abs=0.1), pytest.approx(-200.0, abs=0.1))
    raw = fire_survey.to_raw_items(items)
    assert [(r.seq, r.command, r.x, r.z) for r in raw] == [
        (it.seq, it.command, it.x, it.z) for it in items
    ]


def test_latlon_area_is_the_same_area() -> None:
    corners = [(125.0, -400.0), (125.0, -200.0), (275.0, -200.0), (275.0, -400.0)]
    ll = ";".join(
        f"{HOME.to_geodetic(n, e, 0.0)[0]:.8f},{HOME.to_geodetic(n, e, 0.0)[1]:.8f}"
        for n, e in corners
    )
    poly = survey_plan.area_ne_about(_opts("--area-latlon", ll).request, GCS_HOME)
    assert poly.area == pytest.approx(200.0 * 150.0, rel=1e-5)
    assert poly.bounds == pytest.approx((125.0, -400.0, 275.0, -200.0), abs=0.01)


def test_scenario_zones_are_kept_out(tmp_path: Path) -> None:
    # the fire scenario's farmstead no-fly zone: circle r 50 m at (300, 300)
    opts = _opts("--area", "200,200;200,400;400,400;400,200", "--scenario",
                 "sim/scenarios/fire_survey.toml")  # fmt: skip
    out = tmp_path / "kept_out.plan"
    plan = survey_plan.make_plan(opts.request, GCS_HOME, THERMAL, out)
    wps = [it for it in plan.items if it.command == 16]
    assert len(wps) > 4
    for it in wps:
        n = (it.x * 1e-7 - HOME.lat_deg) * M_PER_DEG_N
        e = (it.y * 1e-7 - HOME.lon_deg) * M_PER_DEG_E
        assert math.hypot(n - 300.0, e - 300.0) > 50.0
    # --plan-out: the tool's .plan is the mission flown, with the zones as its geofence
    assert load_plan(out).items == plan.items
    assert '"polygons"' in out.read_text() or '"circles"' in out.read_text()


def test_without_a_scenario_the_plan_has_no_zones() -> None:
    # the default world's hospital no-fly zone (r 60 m at -250, 250) lies inside this area;
    # without --scenario the survey plans over open ground, as before the plan tool
    opts = _opts("--area=-350,150;-350,400;-150,400;-150,150", "--alt", "40")
    args = survey_plan.tool_arguments(opts.request, GCS_HOME, THERMAL, None)
    assert "--no-zones" in args and not any(a.startswith("--scenario") for a in args)
    assert "--polygon=-350.0,150.0;-350.0,400.0;-150.0,400.0;-150.0,150.0" in args
    plan = survey_plan.make_plan(opts.request, GCS_HOME, THERMAL)
    n = [(it.x * 1e-7 - HOME.lat_deg) * M_PER_DEG_N for it in plan.items if it.command == 16]
    # 200 m across, swath 33.137, spacing 26.51: ceil((200 - 33.137) / 26.51) + 1 = 8 lines,
    # none bent around the zone
    assert plan.lines == 8
    assert len(n) == 2 * 8


def test_latlon_area_is_planned_about_the_vehicles_home() -> None:
    corners = [(125.0, -400.0), (125.0, -200.0), (275.0, -200.0), (275.0, -400.0)]
    ll = ";".join("{:.8f},{:.8f}".format(*HOME.to_geodetic(n, e, 0.0)[:2]) for n, e in corners)
    by_ne = survey_plan.make_plan(_opts("--area", AREA).request, GCS_HOME, THERMAL)
    by_ll = survey_plan.make_plan(_opts("--area-latlon", ll).request, GCS_HOME, THERMAL)
    assert [(it.command, it.z) for it in by_ll.items] == [(it.command, it.z) for it in by_ne.items]
    for a, b in zip(by_ll.items, by_ne.items, strict=True):
        assert abs(a.x - b.x) <= 2 and abs(a.y - b.y) <= 2  # degE7: 2e-7° = 2 cm


# --- command lines ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--area", AREA, "--alt", "0"], "--alt: 0 must be > 0"),
        (["--area", AREA, "--overlap", "1"], "--overlap: 1 must be in [0, 1)"),
        (["--area", AREA, "--speed", "-2"], "--speed: -2 must be in (0, 20]"),
        (["--area", AREA, "--timeout", "0"], "--timeout: 0 must be > 0"),
        (["--area", "0,0;10"], "--area: '10' is not a pair"),
        (["--area", "0,0;a,b;5,5"], "not two numbers"),
        (["--area", "0,0;10,10"], "at least 3 corners, got 2"),
        (["--area", "0,0;10,10;10,0;0,10"], "self-intersecting"),  # a bow tie
        (["--area-latlon", "47.4,8.5;95,8.5;47.5,8.6"], "out of range"),
        (["--area", AREA, "--scenario", "nope.toml"], "no such file nope.toml"),
        # found by the plan tool's dry run before connecting, its flags named as ours
        (["--area", AREA, "--alt", "2000"], "--alt: 2000 must be in (0, 1000] m"),
        (["--area", AREA, "--turnaround", "600"], "--turnaround: 600 must be in [0, 500] m"),
        # the area inside the farmstead no-fly zone (r 50 m at 300, 300)
        (
            [
                "--area",
                "290,290;290,310;310,310;310,290",
                "--scenario",
                "sim/scenarios/fire_survey.toml",
            ],
            "polygon lies inside the exclusion zones",
        ),
        (["--area", AREA, "--scenario", "pyproject.toml"], "--scenario: "),  # not a world
    ],
)
def test_fire_survey_usage_errors(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert fire_survey.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("fire_survey: error: ") and fragment in err


@pytest.mark.parametrize("args", [[], ["--area", AREA, "--area-latlon", "47,8;47.1,8;47,8.1"]])
def test_fire_survey_needs_exactly_one_area(args: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        fire_survey.main(args)
    assert exc.value.code == 2


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--lat", "47.4"], "--lat/--lon: give both or neither"),
        (["--lat", "95", "--lon", "8.5"], "out of range"),
        (["--distance", "0"], "--distance: 0 must be > 0"),
        (["--duration", "-5"], "--duration: -5 must be > 0"),
        (["--every", "nan"], "--every: nan must be > 0"),
    ],
)
def test_fire_track_usage_errors(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert fire_track.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("fire_track: error: ") and fragment in err


def test_fire_track_defaults() -> None:
    opts = fire_track.options_from_args(fire_track.build_parser().parse_args([]))
    assert (opts.lat_deg, opts.distance_m, opts.height_m, opts.duration_s, opts.rtl) == (
        None,
        30.0,
        30.0,
        300.0,
        True,
    )
    assert (opts.url, opts.timeout_s) == ("udpin://0.0.0.0:14540", 10.0)


@pytest.mark.parametrize("mod", [fire_survey, fire_track])
def test_help_names_the_options(mod: Any, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        mod.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--connect" in out and "--timeout" in out
    assert ("--area-latlon" if mod is fire_survey else "--distance") in out


@pytest.mark.parametrize(
    ("mod", "args"),
    [(fire_survey, ["--area", AREA]), (fire_track, ["--lat", "47.4", "--lon", "8.5"])],
)
def test_no_vehicle_is_one_clear_line_and_exit_1(
    mod: Any, args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"udpin://127.0.0.1:{free_udp_port()}"
    assert mod.main([*args, "--connect", url, "--timeout", "0.5"]) == 1
    err = capsys.readouterr().err
    assert err == f"{mod.__name__.split('.')[-1]}: error: no vehicle at {url} after 0.5 s\n"


def test_track_summary_lines() -> None:
    s = fire_track.TrackSummary(
        distances_m=[28.0, 31.0, 35.0], nearest_m=[20.0, 24.0, 30.0, 26.0], tracks=2,
        followed_s=300.0,
    )  # fmt: skip
    assert s.lines(30.0) == [
        "followed 300 s (vehicle clock), 2 fire track(s)",
        "distance to the latest fire report: min 28.0  median 31.0  max 35.0 m (stand-off 30 m)",
        # median of 20, 24, 26, 30 = (24 + 26) / 2
        "distance to the nearest fire track: min 20.0  median 25.0  max 30.0 m (stand-off 30 m)",
    ]
    assert fire_track.TrackSummary().lines(30.0) == [
        "followed 0 s (vehicle clock), 0 fire track(s)"
    ]

"""hexsitl report: the summary's arithmetic on a hand-built square flight, the map and
animation geometry, the input checks, and that every file the report writes opens (PNG,
GIF, HTML whose links all resolve) for a synthetic log and for a real headless flight."""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.flight_log import COLUMNS
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools import report, report_animation
from autopilot.tools.report_animation import frame_rows
from autopilot.tools.report_inputs import DETECTION_COLUMNS, load_inputs
from autopilot.tools.report_map import fit_aspect, hexacopter_segments
from autopilot.tools.report_summary import summarize
from sim.thermal_camera import TRUTH_COLUMNS
from sim.world import default_scenario

DT_S = 0.5
SIDE_M = 100.0
SPEED_M_S = 5.0
ALT_M = 20.0
SP_OFFSET_NE_M = (0.6, 0.8)
"""Setpoint minus truth on every airborne row: a 1.0 m horizontal tracking error."""
EST_OFFSET_E_M = 0.5
DEGRADED_EXTRA_EST_E_M = 3.0
"""Extra estimate error while inside the test scenario's GPS-degraded area."""

SCENARIO_TOML = """
name = "report-test"
seed = 3
[home]
lat_deg = 47.397742
lon_deg = 8.545594
alt_m = 488.0
[[obstacles]]
name = "shed"
kind = "building"
height_m = 8.0
polygon_ne_m = [[30.0, 30.0], [30.0, 50.0], [50.0, 50.0], [50.0, 30.0]]
[[no_fly_zones]]
name = "pond"
center_ne_m = [50.0, -40.0]
radius_m = 15.0
[[gps_degraded]]
name = "east edge"
polygon_ne_m = [[-10.0, 91.0], [-10.0, 110.0], [110.0, 110.0], [110.0, 91.0]]
extra_error_m = 4.0
"""


# --- a synthetic log directory -------------------------------------------------------------


def square_flight() -> dict[str, np.ndarray]:
    """Take-off, a 100 m square at 5 m/s and 20 m (n -> e -> s -> w), landing at home.

    Rows every 0.5 s: 10 rows on the ground, 4 climbing, 4 * 40 around the square (2.5 m
    per row), 4 descending, 10 on the ground after disarming."""
    ground, climb = 10, 4
    per_side = round(SIDE_M / (SPEED_M_S * DT_S))  # 100 / 2.5 = 40
    corners = [(0.0, 0.0), (SIDE_M, 0.0), (SIDE_M, SIDE_M), (0.0, SIDE_M), (0.0, 0.0)]
    pts: list[tuple[float, float, float, float]] = []  # n, e, up, yaw
    pts += [(0.0, 0.0, 0.0, 0.0)] * ground
    pts += [(0.0, 0.0, ALT_M * (k + 1) / climb, 0.0) for k in range(climb)]
    for (n0, e0), (n1, e1) in itertools.pairwise(corners):
        yaw = math.atan2(e1 - e0, n1 - n0)
        pts += [
            (n0 + (n1 - n0) * (k + 1) / per_side, e0 + (e1 - e0) * (k + 1) / per_side, ALT_M, yaw)
            for k in range(per_side)
        ]
    pts += [(0.0, 0.0, ALT_M * (climb - k - 1) / climb, 0.0) for k in range(climb)]
    pts += [(0.0, 0.0, 0.0, 0.0)] * ground
    a = np.asarray(pts)
    rows = a.shape[0]
    log: dict[str, np.ndarray] = {c: np.zeros(rows) for c in COLUMNS}
    log["time_s"] = np.arange(rows) * DT_S
    log["n_m"], log["e_m"], log["d_m"], log["yaw_rad"] = a[:, 0], a[:, 1], -a[:, 2], a[:, 3]
    on_ground = a[:, 2] == 0.0
    log["on_ground"] = on_ground.astype(float)
    log["armed"] = np.ones(rows)
    log["armed"][:ground] = 0.0
    log["armed"][-ground:] = 0.0
    log["vn_m_s"] = np.gradient(a[:, 0], DT_S)
    log["ve_m_s"] = np.gradient(a[:, 1], DT_S)
    log["vd_m_s"] = -np.gradient(a[:, 2], DT_S)
    in_deg = (a[:, 1] > 91.0) & (a[:, 1] < 110.0) & (a[:, 0] >= -10.0) & (a[:, 0] <= 110.0)
    log["est_n_m"] = a[:, 0]
    log["est_e_m"] = a[:, 1] + EST_OFFSET_E_M + np.where(in_deg, DEGRADED_EXTRA_EST_E_M, 0.0)
    log["est_d_m"] = -a[:, 2]
    for k in ("vn", "ve", "vd"):
        log[f"est_{k}_m_s"] = log[f"{k}_m_s"]
        log[f"sp_{k}_m_s"] = np.where(on_ground, np.nan, log[f"{k}_m_s"])
    log["sp_n_m"] = np.where(on_ground, np.nan, a[:, 0] + SP_OFFSET_NE_M[0])
    log["sp_e_m"] = np.where(on_ground, np.nan, a[:, 1] + SP_OFFSET_NE_M[1])
    log["sp_d_m"] = np.where(on_ground, np.nan, -a[:, 2])
    for i in range(6):
        log[f"rotor{i + 1}_rad_s"] = np.where(log["armed"] > 0, 600.0 + 10.0 * i, 0.0)
    log["battery_v"] = 16.8 - 0.002 * np.arange(rows)
    log["battery_a"] = np.where(log["armed"] > 0, 20.0, 0.5)
    log["custom_mode"] = np.where(log["armed"] > 0, 67371008.0, 50593792.0)  # MISSION / HOLD
    log["gnss_fix_type"] = np.full(rows, 3.0)
    log["gnss_satellites"] = np.where(in_deg, 5.0, 9.0)
    log["gnss_eph_m"] = np.where(in_deg, 4.5, 1.0)
    log["gnss_hdop"] = np.where(in_deg, 2.5, 0.9)
    return log


def write_flight_log(directory: Path, log: dict[str, np.ndarray]) -> None:
    data = np.column_stack([log[c] for c in COLUMNS])
    np.savez_compressed(directory / "flight_log.npz", data=data, columns=np.array(COLUMNS))


def write_fire(directory: Path) -> None:
    """A 20 x 20 grid of 5 m cells from (20, 20): fuel except column 10 (a track), ignited
    at cell (10, 5) at t = 30 s, spreading one cell per 5 s, burning for 20 s."""
    rows = cols = 20
    i, j = np.mgrid[0:rows, 0:cols]
    fuel = j != 10
    arrival = 30.0 + 5.0 * np.hypot(i - 10, j - 5)
    arrival[~fuel | (j > 10)] = np.inf
    times = np.arange(0.0, 100.0, 10.0)
    state = np.empty((times.size, rows, cols), dtype=np.int8)
    for k, t in enumerate(times):
        s = np.where(fuel, 1, 0)
        s = np.where(arrival <= t, 2, s)
        s = np.where(arrival <= t - 20.0, 3, s)
        state[k] = s
    np.savez_compressed(
        directory / "fire.npz", times_s=times, state=state, origin_ne_m=np.array([20.0, 20.0]),
        cell_m=np.float64(5.0), arrival_s=arrival,
    )  # fmt: skip


DETECTIONS = [
    # time, true n, e, reported n, e, false alarm, track
    # made on the west side (e = 0, t = 7 .. 26.5 s), in open sky
    (10.0, 70.0, 40.0, 73.0, 44.0, 0, 0),  # error 5 (3-4-5)
    (15.0, 72.0, 40.0, 72.0, 41.0, 0, 0),  # error 1
    (20.0, 60.0, 30.0, 60.0, 30.0, 0, 1),  # error 0
    (60.0, 0.0, 0.0, 20.0, 20.0, 1, -1),  # a false alarm: no error counted
]


def write_detections(directory: Path, rows: list[tuple[float, ...]]) -> None:
    """The stack's detections.csv (no truth) and the simulator's detections_truth.csv,
    keyed by (time, hot-spot index 0)."""
    with (directory / "detections.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(DETECTION_COLUMNS)
        for t, _tn, _te, rn, re_, _fa, track in rows:
            w.writerow([t, 0, rn, re_, 47.4, 8.5, 500.0, 0.9, 600.0, track])
    with (directory / "detections_truth.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRUTH_COLUMNS)
        for t, tn, te, _rn, _re, fa, _track in rows:
            w.writerow([t, 0, fa, tn, te])


def east_side_time_s(log: dict[str, np.ndarray]) -> float:
    """A time at which the square flight is halfway up its east side (in the degraded
    area)."""
    k = int(np.flatnonzero((log["e_m"] == SIDE_M) & (log["n_m"] == 50.0))[0])
    return float(log["time_s"][k])


@pytest.fixture
def log_dir(tmp_path: Path) -> Path:
    d = tmp_path / "log"
    d.mkdir()
    log = square_flight()
    write_flight_log(d, log)
    (d / "scenario.toml").write_text(SCENARIO_TOML)
    run = {
        "scenario_path": "scenario.toml",
        "scenario_name": "report-test",
        "home": [47.397742, 8.545594, 488.0],
        "seed": 7,
        "speedup": None,
        "vehicle": "default",
    }
    (d / "run.json").write_text(json.dumps(run))
    write_fire(d)
    t_east = east_side_time_s(log)
    # made on the east side: the estimate is 0.5 + 3.0 m east of the truth there
    deg = (t_east, 50.0, 120.0, 50.0, 123.5, 0, 2)
    write_detections(d, [*DETECTIONS[:4], deg])
    (d / "flight.tlog").write_bytes(b"")
    return d


# --- summary arithmetic --------------------------------------------------------------------


def test_summary_of_the_square_flight(log_dir: Path) -> None:
    s = summarize(load_inputs(log_dir))
    # 4 sides of 100 m, flown while armed (climb and descent are vertical)
    assert s.distance_m == pytest.approx(400.0)
    # armed rows: total rows (10 + 4 + 160 + 4 + 10 = 188) minus 20 on the ground disarmed;
    # the last armed row's dt counts too (to the first disarmed row): 168 * 0.5 s = 84 s
    assert s.flight_s == pytest.approx(84.0)
    # setpoint - truth = (0.6, 0.8) on every airborne row: sqrt(0.36 + 0.64) = 1.0
    assert s.track_err_mean_m == pytest.approx(1.0)
    assert s.track_err_max_m == pytest.approx(1.0)
    # estimate 0.5 m east everywhere, 3.5 m on the east side (in the degraded area)
    assert s.est_err_max_m == pytest.approx(3.5)
    assert s.landing_from_home_m == pytest.approx(0.0)
    assert s.max_alt_m == pytest.approx(ALT_M)
    assert s.sats_min == 5 and s.eph_max_m == pytest.approx(4.5)
    # inside the area (e 91..110): the north side's e = 92.5, 95, 97.5, 100 (4 rows), the
    # east side's 40 rows and the south side's e = 97.5, 95, 92.5 (3 rows): 47 * 0.5 s
    assert s.degraded_s == pytest.approx(47 * DT_S)
    assert s.modes == ("Mission",)
    # fire: ignition at t = 30 s; at t = 90 s every fuel cell within 12 cells of (10, 5)
    # west of the track (column <= 9) has caught
    assert s.fire_start_s == pytest.approx(30.0)
    assert s.fire_burned_m2 > 0.0


def test_detection_stats_split_open_sky_from_the_degraded_area(log_dir: Path) -> None:
    d = summarize(load_inputs(log_dir)).detections
    assert d is not None
    assert (d.count, d.false_alarms) == (5, 1)
    assert d.first_s == 10.0 and d.first_any_s == 10.0
    # errors 5, 1, 0 in the open, 3.5 (0.5 + 3.0 m east) in the degraded area
    assert d.error_mean_open_m == pytest.approx((5.0 + 1.0 + 0.0) / 3.0)
    assert d.error_mean_degraded_m == pytest.approx(3.5)
    assert d.count_degraded == 1
    assert d.error_mean_m == pytest.approx((5.0 + 1.0 + 0.0 + 3.5) / 4.0)
    assert d.error_max_m == pytest.approx(5.0)
    assert d.tracks == 3  # ids 0, 1, 2 (-1 is a false alarm's)


def test_detections_without_their_truth_file_are_drawn_without_errors(log_dir: Path) -> None:
    (log_dir / "detections_truth.csv").unlink()
    inputs = load_inputs(log_dir)
    dets = inputs.detections
    assert dets is not None and not dets.has_truth and len(dets) == 5
    assert np.all(np.isnan(dets.error_m)) and not np.any(dets.false_alarm)
    assert any("detections_truth.csv" in n for n in inputs.notes)


def test_a_detection_missing_from_the_truth_file_is_an_error(log_dir: Path) -> None:
    path = log_dir / "detections_truth.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n")  # drop the east-side detection's truth
    with pytest.raises(ConfigError, match="hot spot 0"):
        load_inputs(log_dir)


# --- geometry ------------------------------------------------------------------------------


def test_hexacopter_arms_rotate_with_the_yaw() -> None:
    segs = hexacopter_segments(10.0, 20.0, 0.0, 2.0)
    # yaw 0 (nose north): the first arm at 30 deg right of the nose:
    # tip = (e + 2 sin 30, n + 2 cos 30) = (11, 21.732)
    (c, tip) = segs[0]
    assert c == (10.0, 20.0)
    assert tip == pytest.approx((11.0, 20.0 + math.sqrt(3.0)))
    # yaw 90 deg (nose east): that arm points at 120 deg: (sin 120, cos 120) = (0.866, -0.5)
    _, tip = hexacopter_segments(0.0, 0.0, math.pi / 2, 1.0)[0]
    assert tip == pytest.approx((math.sqrt(3.0) / 2, -0.5))
    assert len(segs) == 6


def test_fit_aspect_grows_the_narrow_side_about_its_centre() -> None:
    # 100 wide, 50 high -> 100 high at aspect 1: 25 m more above and below
    assert fit_aspect((0.0, 100.0, 0.0, 50.0), 1.0) == (0.0, 100.0, -25.0, 75.0)
    # 10 wide, 40 high at aspect 2 (h/w) -> 20 wide: 5 m more either side
    assert fit_aspect((0.0, 10.0, 0.0, 40.0), 2.0) == (-5.0, 15.0, 0.0, 40.0)


def _log(rows: int, armed_from: int, armed_to: int) -> dict[str, np.ndarray]:
    armed = np.zeros(rows)
    armed[armed_from:armed_to] = 1.0
    return {"time_s": np.arange(rows) * 0.25, "armed": armed}  # exact in binary


def test_frame_stride_comes_from_the_log_length() -> None:
    # always armed: 30000 rows, 150 frames -> stride 200, rows 0..29800 (150 of them);
    # the last row 29999 is not added (already 150 frames)
    rows = frame_rows(_log(30000, 0, 30000), 150)
    assert rows.size == 150 and rows[1] - rows[0] == 200 and rows[-1] == 29800
    # armed rows 500..1499 at 4 rows/s: 2 s (8 rows) either side -> rows 492..1507, 1016
    # rows, stride ceil(1016 / 50) = 21: 492, 513, ..., 1500 (49 frames), then 1507
    rows = frame_rows(_log(3000, 500, 1500), 50)
    assert rows[0] == 492 and rows[1] == 513 and rows[-2] == 1500 and rows[-1] == 1507
    assert rows.size == 50


@given(st.integers(2, 5000), st.integers(2, 300))
def test_frames_are_increasing_and_at_most_max_frames(rows: int, max_frames: int) -> None:
    r = frame_rows(_log(rows, 0, 0), max_frames)  # never armed: the whole log
    assert 1 <= r.size <= max_frames
    assert r[0] == 0 and np.all(np.diff(r) > 0) and r[-1] <= rows - 1
    assert rows - 1 - r[-1] < math.ceil(rows / max_frames)  # the end is not cut short


# --- input checks --------------------------------------------------------------------------


def test_a_directory_without_a_flight_log_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"no flight_log\.npz"):
        report.write_report(tmp_path)


def test_a_malformed_fire_file_is_named(log_dir: Path) -> None:
    np.savez(log_dir / "fire.npz", times_s=np.zeros(2))
    with pytest.raises(ConfigError, match=r"fire\.npz"):
        load_inputs(log_dir)


def test_a_missing_scenario_file_asks_for_scenario(log_dir: Path) -> None:
    (log_dir / "scenario.toml").unlink()
    with pytest.raises(ConfigError, match="--scenario"):
        load_inputs(log_dir)


def test_a_shipped_scenario_is_drawn_by_name_and_a_bad_name_lists_them(log_dir: Path) -> None:
    assert load_inputs(log_dir, Path("urban")).scenario.name == "zurich-urban"
    with pytest.raises(ConfigError, match=r"--scenario: .*'nowhere'.*fire_survey, open_field"):
        report.write_report(log_dir, scenario=Path("nowhere"))


def test_mp4_without_ffmpeg_is_refused(log_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(report_animation, "mp4_available", lambda: False)
    with pytest.raises(ConfigError, match="ffmpeg"):
        report.write_report(log_dir, animation="mp4")


def test_without_run_json_the_default_scenario_is_assumed_and_said(log_dir: Path) -> None:
    (log_dir / "run.json").unlink()
    inputs = load_inputs(log_dir)
    assert inputs.scenario.name == default_scenario().name
    assert any("run.json" in n for n in inputs.notes)


# --- the files open ------------------------------------------------------------------------


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.refs += [v for k, v in attrs if k in ("src", "href") and v is not None]


def frame_count(path: Path) -> int:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return int(getattr(im, "n_frames", 1))


def check_report(page: Path, expect: set[str]) -> None:
    """Every PNG opens, is not tiny and not blank; the GIF animates; the HTML parses and
    every src / href resolves."""
    out = page.parent
    names = {p.name for p in out.iterdir()}
    assert expect <= names, expect - names
    for png in out.glob("*.png"):
        with Image.open(png) as im:
            assert im.format == "PNG" and min(im.size) > 300, png.name
            assert float(np.asarray(im.convert("L")).var()) > 0.0, f"{png.name} is blank"
    frames = frame_count(out / "flight.gif")
    assert frames > 1
    with Image.open(out / "flight.gif") as gif:
        first = np.asarray(gif.convert("RGB"), dtype=float)
        gif.seek(frames - 1)
        last = np.asarray(gif.convert("RGB"), dtype=float)
        assert np.abs(first - last).sum() > 0.0  # the vehicle moved
    parser = _Links()
    parser.feed(page.read_text(encoding="utf-8"))
    assert "table" in parser.tags and "img" in parser.tags
    assert parser.refs
    for ref in parser.refs:
        assert (out / ref).resolve().is_file(), ref


PLOTS = {"track_map.png", "track_3d.png", "position.png", "velocity.png", "attitude.png",
         "rotors.png", "battery.png", "gnss.png"}  # fmt: skip


def test_report_of_the_synthetic_log(log_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    args = parser.parse_args([str(log_dir), "--max-frames", "40"])
    assert report.run(args) == 0
    page = Path(capsys.readouterr().out.strip())
    assert page == log_dir / "report" / "report.html"
    check_report(page, PLOTS | {"detection_error.png", "fire_area.png", "flight.gif"})
    assert frame_count(page.parent / "flight.gif") <= 40


def test_report_of_a_real_takeoff(tmp_path: Path) -> None:
    """A headless take-off to 10 m on the default scenario, logged as the runner does."""
    home = default_scenario().home
    item = {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": 22,
        "doJumpId": 1,
        "frame": 3,
        "params": [0, 0, 0, None, home.lat_deg, home.lon_deg, 10.0],
    }
    plan = {"fileType": "Plan", "version": 1, "groundStation": "test",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 5,
                        "hoverSpeed": 5, "items": [item],
                        "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m]},
            "geoFence": {"version": 2, "polygons": [], "circles": []},
            "rallyPoints": {"version": 2, "points": []}}  # fmt: skip
    (tmp_path / "t.plan").write_text(json.dumps(plan))
    v = Vehicle(VehicleConfig(auto_start=True, links=0))
    v.preload_plan(tmp_path / "t.plan")
    v.run_for(20.0)
    log_dir = tmp_path / "log"
    v.log.save(log_dir)
    out = tmp_path / "elsewhere"
    page = report.write_report(log_dir, out, max_frames=20)
    assert page == out / "report.html"
    check_report(page, PLOTS | {"flight.gif"})
    s = summarize(load_inputs(log_dir))
    assert 9.0 < s.max_alt_m < 11.5  # climbed to the 10 m take-off altitude
    assert s.distance_m < 5.0  # straight up


def test_animation_frame_count_follows_max_frames(log_dir: Path, tmp_path: Path) -> None:
    path = report_animation.write_animation(load_inputs(log_dir), tmp_path / "a.gif", max_frames=12)
    # 188 rows, armed 10..177 padded by 2 s (4 rows): rows 6..181 = 176 rows,
    # stride ceil(176 / 12) = 15: rows 6, 21, ..., 171 (12 frames), 181 not added
    assert frame_count(path) == 12

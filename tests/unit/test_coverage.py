"""autopilot.tools.coverage: achieved camera coverage from a flight log and planned coverage from a
plan, on hand-computed straight-line cases.

Default thermal camera: hfov 45 deg, vfov 35 deg, 2 frames/s. At 50 m over flat ground a
nadir image is 2·50·tan(22.5°) = 100 (√2 - 1) = 41.421 m across and 2·50·tan(17.5°) =
31.530 m along. With heading north the across axis is east-west.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from autopilot.sitl.qgc_plan import load_plan
from autopilot.tools import survey_patterns as sp
from autopilot.tools.coverage import (
    achieved_coverage,
    camera_footprints,
    frame_rows,
    planned_coverage,
    survey_lines,
)
from sim.world import load_scenario

ROOT = Path(__file__).resolve().parents[2]
ACROSS_50_M = 100.0 * (math.sqrt(2.0) - 1.0)  # 41.421 m
ALONG_50_M = 100.0 * math.tan(math.radians(17.5))  # 31.530 m
RECT = box(50.0, -50.0, 150.0, 50.0)  # n 50..150, e -50..50: 100 m x 100 m = 10 000 m^2


def straight_log(
    e_m: float = 0.0, yaw_rad: float = 0.0, alt_m: float = 50.0, n_end_m: float = 200.0
) -> dict[str, np.ndarray]:
    """A 50 Hz log flying north along e = e_m from n = 0 to n_end_m at 10 m/s."""
    t = np.arange(0.0, n_end_m / 10.0 + 1e-9, 0.02)
    k = t.size
    return {
        "time_s": t,
        "n_m": 10.0 * t,
        "e_m": np.full(k, e_m),
        "d_m": np.full(k, -alt_m),
        "yaw_rad": np.full(k, yaw_rad),
        "armed": np.ones(k),
        "on_ground": np.zeros(k),
    }


def test_straight_line_at_50_m_covers_the_swath_width_of_a_rectangle() -> None:
    # the track runs n 0..200, past both ends of the rectangle (n 50..150), so the covered
    # part is the full 100 m length x 41.421 m: 4142.1 / 10000 = √2 - 1 = 0.41421
    cov = achieved_coverage(straight_log(), RECT)
    assert cov.fraction == pytest.approx(math.sqrt(2.0) - 1.0, rel=1e-9)
    assert cov.area_m2 == pytest.approx(10_000.0)
    assert cov.frames == 41  # 20 s of flight, one frame every 0.5 s from t = 0: 0..20 s


def test_a_line_near_the_edge_covers_only_what_is_inside() -> None:
    # centre e = 40: the swath spans e 40 - 20.711 = 19.289 .. 60.711, of which
    # 19.289 .. 50 is inside: 30.711 m x 100 m / 10 000 m^2 = 0.30711
    cov = achieved_coverage(straight_log(e_m=40.0), RECT)
    assert cov.fraction == pytest.approx((50.0 - (40.0 - 0.5 * ACROSS_50_M)) / 100.0, rel=1e-9)


def test_heading_east_turns_the_narrow_side_across_the_track() -> None:
    # yaw 90 deg: the image's 35 deg axis now lies east-west, 31.530 m wide
    cov = achieved_coverage(straight_log(yaw_rad=0.5 * math.pi), RECT)
    assert cov.fraction == pytest.approx(ALONG_50_M / 100.0, rel=1e-9)


def test_frames_on_the_ground_or_disarmed_do_not_count() -> None:
    # disarmed while n < 100: frames from n = 100 on; the first image reaches 15.765 m
    # behind it, so n 84.235..150 is seen: 65.765 m x 41.421 m / 10 000 = 0.27241
    log = straight_log()
    log["armed"] = np.where(log["n_m"] < 100.0 - 1e-9, 0.0, 1.0)
    cov = achieved_coverage(log, RECT)
    expected = (150.0 - (100.0 - 0.5 * ALONG_50_M)) * ACROSS_50_M / 10_000.0
    assert cov.fraction == pytest.approx(expected, rel=1e-9)
    log["on_ground"] = np.ones_like(log["on_ground"])
    assert achieved_coverage(log, RECT).fraction == 0.0


def test_frame_rows_take_one_row_per_frame_interval_while_airborne() -> None:
    t = np.arange(0.0, 2.0 + 1e-9, 0.02)  # 101 rows
    air = t >= 0.5 - 1e-9
    rows = frame_rows(t, air, 0.5)
    assert t[rows].tolist() == pytest.approx([0.5, 1.0, 1.5, 2.0])
    assert frame_rows(t, np.zeros_like(air), 0.5).size == 0
    with pytest.raises(ValueError):
        frame_rows(t, air, 0.0)


def test_footprints_follow_the_sampling_interval() -> None:
    # 20 s of flight: every 0.5 s -> 41 footprints, every 2 s -> 11, each 41.421 x 31.530
    log = straight_log()
    assert len(camera_footprints(log)) == 41
    fps = camera_footprints(log, interval_s=2.0)
    assert len(fps) == 11
    assert fps[0].area == pytest.approx(ACROSS_50_M * ALONG_50_M, rel=1e-9)


def test_planned_coverage_of_the_same_line_matches_the_achieved() -> None:
    # a line n 0..200 with a 41.421 m flat-ended swath: the same 0.41421 as flown
    swath = sp.footprint_width_m(50.0, math.radians(45.0))
    assert swath == pytest.approx(ACROSS_50_M)
    assert planned_coverage([((0.0, 0.0), (200.0, 0.0))], swath, RECT) == pytest.approx(
        math.sqrt(2.0) - 1.0, rel=1e-9
    )
    assert planned_coverage([], swath, RECT) == 0.0
    with pytest.raises(ValueError):
        planned_coverage([((0.0, 0.0), (1.0, 0.0))], 0.0, RECT)
    with pytest.raises(ValueError):
        planned_coverage([((0.0, 0.0), (1.0, 0.0))], 10.0, Polygon())


def test_planned_coverage_is_the_lawnmowers_own_figure() -> None:
    area = box(0.0, 0.0, 180.0, 130.0)
    lm = sp.lawnmower(area, 30.0, 0.1, bearing_rad=0.0)
    assert planned_coverage(lm.lines_ne_m, lm.swath_width_m, area) == pytest.approx(
        lm.coverage_fraction, rel=1e-12
    )


def test_survey_lines_of_the_demo_plan() -> None:
    # hexsitl plan survey --polygon 100..300 x -400..-200 --alt 40 --overlap 0.2:
    # swath 2·40·tan(22.5°) = 33.137 m, spacing 0.8 x 33.137 = 26.51 m, width 200 m ->
    # ceil((200 - 33.137) / 26.51) + 1 = 8 lines, each from e = -200 to -400 or back
    home = load_scenario(ROOT / "sim/scenarios/fire_survey.toml").home
    items = load_plan(ROOT / "gcs_scripts/missions/fire_survey_demo.plan")[0]
    sl = survey_lines(items, home)
    assert len(sl.lines_ne_m) == 8
    assert sl.altitude_m == 40.0
    assert sl.swath_width_m() == pytest.approx(80.0 * (math.sqrt(2.0) - 1.0))
    ns = [line[0][0] for line in sl.lines_ne_m]
    assert np.diff(ns) == pytest.approx([-26.51] * 7, abs=0.02)
    for (n0, e0), (n1, e1) in sl.lines_ne_m:
        assert n0 == pytest.approx(n1)
        assert sorted((e0, e1)) == pytest.approx([-400.0, -200.0], abs=0.01)
    # lines 107.2..292.8 +- 16.57 m span 90.65..309.36: the whole 200 m square
    area = box(100.0, -400.0, 300.0, -200.0)
    assert planned_coverage(sl.lines_ne_m, sl.swath_width_m(), area) == pytest.approx(1.0, abs=1e-4)


@settings(max_examples=30, deadline=None)
@given(
    e_m=st.floats(-80.0, 80.0),
    w1=st.floats(1.0, 60.0),
    w2=st.floats(1.0, 60.0),
)
def test_planned_coverage_is_a_fraction_growing_with_the_swath(
    e_m: float, w1: float, w2: float
) -> None:
    lines = [((0.0, e_m), (200.0, e_m))]
    lo, hi = sorted((w1, w2))
    a, b = planned_coverage(lines, lo, RECT), planned_coverage(lines, hi, RECT)
    assert 0.0 <= a <= b + 1e-12 <= 1.0 + 1e-12


def test_survey_legs_include_the_connecting_legs() -> None:
    # 16 waypoints: 8 lines in pairs, or 15 legs (8 lines + 7 connections 26.5 m long)
    home = load_scenario(ROOT / "sim/scenarios/fire_survey.toml").home
    items = load_plan(ROOT / "gcs_scripts/missions/fire_survey_demo.plan")[0]
    legs = survey_lines(items, home, legs=True).lines_ne_m
    assert len(legs) == 15
    assert legs[0] == survey_lines(items, home).lines_ne_m[0]
    assert math.dist(*legs[1]) == pytest.approx(26.51, abs=0.02)

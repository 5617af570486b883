"""autopilot.tools.gnss_figures: the leg geometry, the statistics, the mission files and the map
image, on hand-built inputs (the flown figures are tests/integration/test_gnss_missions.py)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.sitl.qgc_plan import load_plan
from autopilot.tools.bench import standard_mission
from autopilot.tools.gnss_figures import (
    AUTO_MISSION,
    MAP_DPI,
    MAP_FIGSIZE_IN,
    OPEN_LEG,
    STREET_LEG,
    LegRun,
    LegStats,
    Track,
    figure_scenario,
    leg_coordinates,
    leg_stats,
    leg_table,
    survey_legs,
    windy_scenario,
    write_hdop_map_png,
    write_leg_plan,
)
from sim.world import Obstacle, World, default_scenario, load_scenario

HOME = default_scenario().home


# --- leg geometry --------------------------------------------------------------------------


def test_cross_track_is_positive_to_the_right_of_travel() -> None:
    north = np.array([5.0]), np.array([2.0])
    along, cross = leg_coordinates(*north, (0.0, 0.0), (10.0, 0.0))
    # flying north, a point 2 m east is 2 m to the right, 5 m along
    assert (along[0], cross[0]) == (5.0, 2.0)
    along, cross = leg_coordinates(np.array([-3.0]), np.array([4.0]), (0.0, 0.0), (0.0, 10.0))
    # flying east, 3 m south is to the right: cross = -rn*ue + re*un = -(-3)(1) + 4(0) = 3
    assert (along[0], cross[0]) == (4.0, 3.0)


coord = st.floats(-500.0, 500.0, allow_nan=False)


@given(coord, coord, coord, coord, coord, coord)
def test_along_and_cross_split_the_distance_from_the_start(
    an: float, ae: float, bn: float, be: float, pn: float, pe: float
) -> None:
    if math.hypot(bn - an, be - ae) < 1.0:
        return
    along, cross = leg_coordinates(np.array([pn]), np.array([pe]), (an, ae), (bn, be))
    # an orthonormal frame: along^2 + cross^2 = |p - a|^2
    d2 = (pn - an) ** 2 + (pe - ae) ** 2
    assert float(along[0] ** 2 + cross[0] ** 2) == pytest.approx(d2, rel=1e-9, abs=1e-6)


# --- statistics ----------------------------------------------------------------------------


def _track(rows: Sequence[tuple[float, ...]]) -> Track:
    """rows: (n, e, est_n, est_e, sats, hdop, fix, seq, mode)."""
    a = np.asarray(rows, dtype=float)
    k = len(rows)
    return Track(
        time_s=np.arange(k) * 0.5,
        truth_ned_m=np.column_stack([a[:, 0], a[:, 1], np.full(k, -12.0)]),
        est_ned_m=np.column_stack([a[:, 2], a[:, 3], np.full(k, -12.0)]),
        satellites=a[:, 4],
        hdop=a[:, 5],
        fix_type=a[:, 6],
        mission_seq=a[:, 7],
        custom_mode=a[:, 8],
        local_position_valid=np.ones(k),
        mission_complete=False,
        landed_and_disarmed=False,
    )


def test_leg_stats_by_hand() -> None:
    m = AUTO_MISSION
    # leg (0, 0) -> (100, 0) north; window 10..90 m along; samples 0.5 s apart
    rows = [
        (5.0, 9.0, 5.0, 9.0, 8, 1.0, 3, 3, m),  # before the window
        (20.0, 0.3, 20.0, 0.3, 8, 1.0, 3, 3, m),  # est = truth: error 0
        (22.0, -0.4, 25.0, 3.6, 6, 2.0, 3, 3, m),  # est off by (3, 4): 5 m
        (24.0, 1.2, 24.0, 2.2, 3, 99.99, 0, 3, m),  # no fix: not in the HDOP figures
        (26.0, 5.0, 26.0, 5.0, 8, 1.0, 3, 2, m),  # another leg (seq 2)
        (28.0, 7.0, 28.0, 7.0, 8, 1.0, 3, 3, m + 1.0),  # not in AUTO.MISSION
        (95.0, 9.0, 95.0, 9.0, 8, 1.0, 3, 3, m),  # past the window
    ]
    s = leg_stats(_track(rows), (0.0, 0.0), (100.0, 0.0), 3, (10.0, 90.0))
    assert s.samples == 3
    assert s.cross_mean_abs_m == pytest.approx((0.3 + 0.4 + 1.2) / 3)  # 0.6333
    assert s.cross_rms_m == pytest.approx(math.sqrt((0.09 + 0.16 + 1.44) / 3))  # 0.7506
    assert s.cross_max_m == pytest.approx(1.2)
    assert s.est_err_rms_m == pytest.approx(math.sqrt((0 + 25 + 1) / 3))  # 2.944
    assert s.est_err_max_m == pytest.approx(5.0)
    assert (s.sats_min, s.sats_mean) == (3, pytest.approx(17 / 3))
    assert (s.hdop_median, s.hdop_max) == (1.5, 2.0)  # over the two fixes only
    assert s.fix_fraction == pytest.approx(2 / 3)
    # 2 m north in 0.5 s with 0.7 / 1.6 m sideways: hypot(2, 0.7) / 0.5, hypot(2, 1.6) / 0.5
    assert s.speed_median_m_s == pytest.approx(
        float(np.median([math.hypot(2.0, 0.7) / 0.5, math.hypot(2.0, 1.6) / 0.5]))
    )


def test_leg_stats_refuses_a_window_with_fewer_than_two_samples() -> None:
    rows = [(20.0, 0.0, 20.0, 0.0, 8, 1.0, 3, 3, AUTO_MISSION)]
    with pytest.raises(ValueError, match="only 1 samples"):
        leg_stats(_track(rows), (0.0, 0.0), (100.0, 0.0), 3, (10.0, 90.0))


def test_leg_table_names_a_failsafe_and_a_missing_window() -> None:
    s = LegStats(10, 0.1, 0.2, 0.3, 0.4, 0.5, 7, 7.5, 1.1, 1.3, 1.0, 1.0, 5.0)
    runs = [
        LegRun("open", 1, s, True, math.nan, ("Mission",)),
        LegRun("street", 1, None, False, 57.3, ("Mission", "Land")),
    ]
    lines = leg_table(runs).splitlines()
    assert lines[2] == (
        "| open | 1 | yes | 0.10 / 0.20 / 0.30 | 0.40 / 0.50 | 7 / 7.5 | 1.10 / 1.30 | Mission |"
    )
    assert lines[3] == "| street | 1 | failsafe at 57 m | – | – | – | – | Mission → Land |"


# --- missions ------------------------------------------------------------------------------


def test_leg_plan_round_trips_through_the_vehicles_plan_reader(tmp_path: Path) -> None:
    path = write_leg_plan(tmp_path / "street.plan", HOME, STREET_LEG, alt_m=12.0)
    items = load_plan(path)[0]
    assert [it.command for it in items] == [22, 16, 16, 16, 20]  # takeoff, 3 WPs, RTL
    for it, (n, e) in zip(items[2:4], STREET_LEG, strict=True):
        pn, pe, _ = HOME.to_ned(it.x / 1e7, it.y / 1e7, HOME.alt_m)
        assert (pn, pe) == (pytest.approx(n, abs=0.02), pytest.approx(e, abs=0.02))  # degE7
        assert it.z == 12.0


def test_the_two_legs_differ_only_by_an_eastward_shift() -> None:
    (a, b), (c, d) = STREET_LEG, OPEN_LEG
    assert (c[0], d[0]) == (a[0], b[0]) and c[1] - a[1] == d[1] - b[1] == 150.0
    # mid-street: halfway between the canyon blocks' facing walls (e 140 and 160)
    assert a[1] == b[1] == 150.0


def test_survey_legs_are_the_benchmark_missions_legs(tmp_path: Path) -> None:
    items = load_plan(standard_mission(tmp_path / "s.plan"))[0]
    wps = [HOME.to_ned(it.x / 1e7, it.y / 1e7, HOME.alt_m)[:2] for it in items[1:11]]
    for k, (a, b) in enumerate(survey_legs()):
        for got, want in ((wps[2 * k], a), (wps[2 * k + 1], b)):
            assert got == (pytest.approx(want[0], abs=0.02), pytest.approx(want[1], abs=0.02))


def test_windy_scenario_keeps_home_and_seed() -> None:
    base = figure_scenario()  # the urban scenario the documented figures were made in
    assert base == load_scenario("urban")
    sc = windy_scenario(8.0, "moderate")
    assert (sc.home, sc.seed, sc.degraded_areas) == (base.home, base.seed, base.degraded_areas)
    assert sc.obstacles == ()
    assert (sc.wind.speed_m_s, sc.wind.turbulence) == (8.0, "moderate")
    assert sc.wind.w20_m_s == 15.4  # MIL-F-8785C moderate: W20 = 30 kn
    assert windy_scenario(open_field=False).obstacles == base.obstacles


# --- the map image -------------------------------------------------------------------------


def test_map_png_opens_and_has_the_documented_size(tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    square = ((-10.0, -10.0), (-10.0, 10.0), (10.0, 10.0), (10.0, -10.0))
    block = Obstacle("block", "building", square, 30.0)
    world = World(replace(default_scenario(), obstacles=(block,)))
    png = tmp_path / "map.png"
    hd, count = write_hdop_map_png(png, world, extent_m=100.0, step_m=20.0, heights_m=(2.0, 40.0))
    img = mpimg.imread(str(png))
    # 13 x 11 inches at 100 dpi for two rows (5.5 inches per row)
    assert (
        img.shape[:2]
        == (round(MAP_FIGSIZE_IN[1] * MAP_DPI), round(MAP_FIGSIZE_IN[0] * MAP_DPI))
        == (1100, 1300)
    )
    # the returned grid is the last height's: at 40 m the 30 m block hides nothing, and
    # the centre cell (row 5, column 5 of -100..100 step 20) is the block's roof
    assert count.shape == (11, 11)
    assert count.min() == count.max() >= 4 and not np.isnan(hd).any()
    one = tmp_path / "one.png"
    write_hdop_map_png(one, world, extent_m=100.0, step_m=20.0, heights_m=(2.0,))
    assert mpimg.imread(str(one)).shape[:2] == (550, 1300)  # one row: 5.5 inches

"""The cooperative survey without vehicles: the strip split, the merge of the vehicles'
fire reports, the command line; and the monitor's one-row-per-sysid view.

The flight against a real fleet is tests/integration/test_cooperative_survey.py.
"""

from __future__ import annotations

import itertools
import math

import pytest

from autopilot.lib.geodesy import PX4_SITL_HOME
from gcs_scripts import cooperative_survey as coop
from gcs_scripts import monitor
from gcs_scripts.fire_reports import FireRecord, distance_m
from gcs_scripts.survey_plan import UsageError

HOME = PX4_SITL_HOME


def _fire(track: int, n_m: float, e_m: float, unc_m: float, *, conf: float = 0.9,
          t_s: float = 100.0, count: int = 10) -> FireRecord:  # fmt: skip
    lat, lon, _ = HOME.to_geodetic(n_m, e_m, 0.0)
    return FireRecord(track, lat, lon, conf, t_s, t_s + 5.0, count=count, uncertainty_m=unc_m)


# --- the strips -------------------------------------------------------------------------


def test_a_rectangle_splits_into_equal_strips_along_east() -> None:
    # 100 m x 80 m, 2 vehicles: two strips 40 m wide, west first
    strips = coop.split_strips([(125, -340), (125, -260), (225, -260), (225, -340)], 2)
    assert [s.bounds for s in strips] == [(125, -340, 225, -300), (125, -300, 225, -260)]
    assert [s.area for s in strips] == [4000.0, 4000.0]


def test_strips_of_a_triangle_cover_it_exactly() -> None:
    tri = [(0.0, 0.0), (300.0, 150.0), (0.0, 300.0)]
    strips = coop.split_strips(tri, 3)
    assert sum(s.area for s in strips) == pytest.approx(0.5 * 300 * 300)
    for a, b in itertools.pairwise(strips):
        assert a.intersection(b).area == pytest.approx(0.0, abs=1e-6)  # no overlap


def test_a_strip_seen_from_another_home_is_shifted() -> None:
    strip = coop.split_strips([(0, 0), (0, 10), (10, 10), (10, 0)], 1)[0]
    # a vehicle whose home is 3 m north of the lead's sees the strip 3 m further south
    corners = coop.shifted(strip, 3.0, 0.0)
    assert sorted(corners) == [(-3.0, 0.0), (-3.0, 10.0), (7.0, 0.0), (7.0, 10.0)]


def test_a_degenerate_area_is_a_usage_error() -> None:
    with pytest.raises(UsageError, match="simple polygon"):
        coop.split_strips([(0, 0), (10, 10), (0, 10), (10, 0)], 2)  # a bow tie


# --- merging the reports ------------------------------------------------------------------


def test_one_fire_seen_by_two_vehicles_is_one_row() -> None:
    # 4 m apart, uncertainties 3 m and 2 m: 4 <= 3 + 2, the same fire
    merged = coop.merge_reports({1: [_fire(3, 200.0, -300.0, 3.0)],
                                 2: [_fire(1, 204.0, -300.0, 2.0, t_s=90.0)]})  # fmt: skip
    assert len(merged) == 1
    f = merged[0]
    assert f.seen_by == [(1, 3), (2, 1)]
    assert f.first_seen_s == 90.0 and f.last_seen_s == 105.0
    assert f.detections == 20
    # inverse-variance mean: weights 1/9 and 1/4 -> north = (200/9 + 204/4) / (1/9 + 1/4)
    # = 202.77 m; uncertainty 1 / sqrt(1/9 + 1/4) = 1.664 m
    n, e, _ = HOME.to_ned(f.lat_deg, f.lon_deg, 0.0)
    assert n == pytest.approx((200 / 9 + 204 / 4) / (1 / 9 + 1 / 4), abs=0.05)
    assert e == pytest.approx(-300.0, abs=0.05)
    assert f.uncertainty_m == pytest.approx(1.0 / math.sqrt(1 / 9 + 1 / 4), rel=1e-9)


def test_fires_farther_apart_than_their_uncertainty_stay_apart() -> None:
    # 6 m apart, 3 m + 2 m = 5 m: two fires
    merged = coop.merge_reports({1: [_fire(1, 200.0, -300.0, 3.0)],
                                 2: [_fire(1, 206.0, -300.0, 2.0)]})  # fmt: skip
    assert len(merged) == 2
    assert {tuple(f.seen_by) for f in merged} == {((1, 1),), ((2, 1),)}


def test_a_vehicles_own_tracks_are_not_merged_here() -> None:
    # vehicle 1's tracker kept two tracks 2 m apart: its call, not the merge's
    merged = coop.merge_reports({1: [_fire(1, 0.0, 0.0, 5.0), _fire(2, 2.0, 0.0, 5.0)]})
    assert len(merged) == 2


def test_chains_across_three_vehicles_join_and_missing_uncertainty_has_a_default() -> None:
    # no stated uncertainty: DEFAULT_UNCERTAINTY_M (5 m) each; 8 m steps <= 10 m: one chain
    merged = coop.merge_reports({
        1: [_fire(1, 0.0, 0.0, math.nan)],
        2: [_fire(1, 8.0, 0.0, math.nan)],
        3: [_fire(1, 16.0, 0.0, math.nan)],
    })  # fmt: skip
    assert len(merged) == 1 and len(merged[0].seen_by) == 3
    assert distance_m(merged[0].lat_deg, merged[0].lon_deg, *HOME.to_geodetic(8.0, 0.0, 0.0)[:2]
                      ) == pytest.approx(0.0, abs=0.05)  # fmt: skip


def test_merged_table_has_one_row_per_fire() -> None:
    merged = coop.merge_reports({1: [_fire(1, 0.0, 0.0, 2.0)], 2: [_fire(4, 100.0, 0.0, 2.0)]})
    lines = coop.merged_table(merged)
    assert lines[0].startswith("fire      lat deg")
    assert len(lines) == 3
    assert lines[1].rstrip().endswith("1:1") and lines[2].rstrip().endswith("2:4")
    assert "(no fire reported)" in coop.merged_table([])[1]


# --- the command line ----------------------------------------------------------------------


def test_default_urls_follow_px4_numbering() -> None:
    ns = coop.build_parser().parse_args(["--vehicles", "3", "--area", "0,0;0,100;100,100;100,0"])
    opts = coop.coop_options_from_args(ns)
    assert opts.urls == ("udpin://0.0.0.0:14540", "udpin://0.0.0.0:14541", "udpin://0.0.0.0:14542")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--vehicles", "0"], "--vehicles: 0 out of range"),
        (["--vehicles", "2", "--urls", "udpin://0.0.0.0:1"], "--urls: 1 URLs for 2 vehicles"),
        (["--csv", "x.csv"], "--csv / --plan-out"),
    ],
)
def test_bad_arguments_exit_2_naming_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert coop.main(["--area", "0,0;0,100;100,100;100,0", *argv]) == 2
    assert message in capsys.readouterr().err


# --- the monitor's fleet view ------------------------------------------------------------------


def test_monitor_shows_one_row_per_sysid_in_order() -> None:
    snaps = [
        monitor.Snapshot(sysid=2, flight_mode="MISSION", armed=True, in_air=True, rel_alt_m=40.0,
                         lat_deg=47.4, lon_deg=8.5, vn_m_s=3.0, ve_m_s=4.0, battery_pct=80.0,
                         gps_fix="FIX_3D", gps_sats=12, mission_current=3, mission_total=10,
                         fires=(_fire(1, 0, 0, 2.0),)),
        monitor.Snapshot(sysid=1, flight_mode="HOLD"),
    ]  # fmt: skip
    rows = monitor.format_rows(snaps).splitlines()
    assert len(rows) == 3 and rows[0].startswith("sysid")
    assert rows[1].split()[:2] == ["1", "HOLD"]
    two = rows[2].split()
    assert two[:5] == ["2", "MISSION", "ARMED", "in", "air"]
    assert "40.0" in two and "5.00" in two  # ground speed hypot(3, 4) = 5 m/s
    assert "3/10" in two and two[-2] == "1"  # mission progress, one fire heard


def test_monitor_fleet_arguments() -> None:
    ns = monitor.build_parser().parse_args(["--urls", "a,b", "--vehicles", "2"])
    assert (ns.urls, ns.vehicles) == ("a,b", 2)
    assert monitor.main(["--vehicles", "0"]) == 2

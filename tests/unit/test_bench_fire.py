"""autopilot.tools.bench_fire: the metric functions on synthetic detection records and logs, the
open (no degraded area) variant of the scenario, the CLI's input checks, and a 30 s piece
of the headless survey flight."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from autopilot.lib.config_error import ConfigError
from autopilot.payload.fire_detection import CSV_COLUMNS, DetectionRecord
from autopilot.tools.bench_fire import (
    Flight,
    add_arguments,
    demo_plan_path,
    demo_scenario_path,
    error_stats,
    final_id,
    first_confirmed_fire_s,
    first_detection_s,
    fly,
    format_table,
    join_detections,
    open_variant,
    run,
    score_flight,
    strip_degraded_tables,
    summarize_variant,
    takeoff_time_s,
    track_counts,
)
from autopilot.tools.detection_truth import ScoredDetection, load_scored
from autopilot.tools.report_inputs import load_inputs
from sim.thermal_camera import TRUTH_COLUMNS
from sim.world import load_scenario


def rec(
    t: float,
    track: int,
    false_alarm: bool = False,
    true_ne: tuple[float, float] = (0.0, 0.0),
    reported_ne: tuple[float, float] = (0.0, 0.0),
) -> ScoredDetection:
    """A stack record joined with its truth (as the bench scores them)."""
    r = DetectionRecord(t, 0, *reported_ne, 47.0, 8.0, 488.0, 0.9, 800.0, track)
    return ScoredDetection(r, false_alarm, *true_ne)


# track 1: two false alarms (a false track); track 2: fire at 3 s and 5 s (confirmed at
# 5 s); track 3: one fire detection at 4 s (not confirmed)
RECORDS = (
    rec(1.0, 1, True),
    rec(2.0, 1, True),
    rec(3.0, 2),
    rec(4.0, 3),
    rec(5.0, 2),
)


def test_error_stats_by_hand() -> None:
    # [1, 2, 3, 4]: mean 2.5, median 2.5, p95 at rank 0.95 x 3 = 2.85 -> 3 + 0.85 = 3.85
    s = error_stats([4.0, 1.0, math.nan, 3.0, 2.0])
    assert (s.count, s.mean_m, s.median_m, s.max_m) == (4, 2.5, 2.5, 4.0)
    assert s.p95_m == pytest.approx(3.85)
    empty = error_stats([])
    assert empty.count == 0 and math.isnan(empty.mean_m)


def test_first_detection_skips_false_alarms() -> None:
    assert first_detection_s(RECORDS) == 3.0
    assert math.isnan(first_detection_s(RECORDS[:2]))


def test_first_confirmed_fire_is_the_second_detection_of_a_real_track() -> None:
    # track 1 is confirmed at 2 s but holds only false alarms; track 2 confirms at 5 s
    assert first_confirmed_fire_s(RECORDS) == 5.0
    assert first_confirmed_fire_s(RECORDS, confirm_count=1) == 3.0
    assert math.isnan(first_confirmed_fire_s(RECORDS[:4]))


def test_track_counts() -> None:
    c = track_counts(RECORDS)
    # 3 fire detections, 2 false alarms; confirmed: track 1 (false), track 2 (fire)
    assert (c.detections, c.false_alarms, c.tracks, c.false_tracks) == (3, 2, 1, 1)


def test_counts_follow_what_the_tracker_confirmed_and_announced() -> None:
    # the tracker confirmed only track 2 (track 1's two false alarms were one frame apart
    # too few): no false track; its report went out as id 5, merged into 2 at 6 s
    c = track_counts(RECORDS, confirmed_ids=frozenset({2}))
    assert (c.detections, c.false_alarms, c.tracks, c.false_tracks) == (3, 2, 1, 0)
    merges = ((6.0, 2, (5,)),)
    assert final_id(5, merges) == 2 and final_id(3, merges) == 3
    assert first_confirmed_fire_s(RECORDS, announced=[(5.5, 5)], merge_log=merges) == 5.5
    # an announcement of the false-alarm track does not count as the first fire
    assert first_confirmed_fire_s(RECORDS, announced=[(2.0, 1), (5.5, 2)]) == 5.5
    assert math.isnan(first_confirmed_fire_s(RECORDS, announced=[]))


def synthetic_log() -> dict[str, np.ndarray]:
    """Rows at 0, 0.02, ..., 10 s; on the ground until 2 s; vehicle at (100, 0) 40 m up,
    heading north, its estimate 1 m north and 2 m east of the truth; receiver eph 2.5 m."""
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.02), 6)
    k = t.size
    return {
        "time_s": t,
        "n_m": np.full(k, 100.0),
        "e_m": np.zeros(k),
        "d_m": np.full(k, -40.0),
        "yaw_rad": np.zeros(k),
        "armed": np.where(t >= 1.0, 1.0, 0.0),
        "on_ground": np.where(t < 2.0, 1.0, 0.0),
        "est_n_m": np.full(k, 101.0),
        "est_e_m": np.full(k, 2.0),
        "gnss_eph_m": np.full(k, 2.5),
    }


def test_takeoff_is_the_first_armed_row_off_the_ground() -> None:
    assert takeoff_time_s(synthetic_log()) == 2.0
    log = synthetic_log()
    log["armed"][:] = 0.0
    assert math.isnan(takeoff_time_s(log))


def test_join_detections_takes_the_position_error_out() -> None:
    # the estimate is (+1, +2) m off; a detection reported (+1.3, +2.4) m from its cell
    # leaves a residual of |(0.3, 0.4)| = 0.5 m; one reported exactly (+1, +2) off, 0
    log = synthetic_log()
    eph = np.full(log["time_s"].shape, 0.4)
    recs = [
        rec(3.0, 1, true_ne=(110.0, 5.0), reported_ne=(111.3, 7.4)),
        rec(4.5, 1, true_ne=(90.0, -5.0), reported_ne=(91.0, -3.0)),
        rec(5.0, 2, True, true_ne=(0.0, 0.0), reported_ne=(50.0, 50.0)),  # ignored
    ]
    g = join_detections(recs, log, eph)
    assert g.time_s.tolist() == [3.0, 4.5]
    assert g.error_m == pytest.approx([math.hypot(1.3, 2.4), math.sqrt(5.0)])
    assert g.est_error_m == pytest.approx([math.sqrt(5.0)] * 2)
    assert g.residual_m == pytest.approx([0.5, 0.0], abs=1e-9)
    assert g.est_eph_m.tolist() == [0.4, 0.4]
    assert g.receiver_eph_m.tolist() == [2.5, 2.5]
    assert g.inside([box(50.0, -10.0, 150.0, 10.0)]).tolist() == [True, True]
    assert g.inside([box(0.0, 0.0, 1.0, 1.0)]).tolist() == [False, False]
    with pytest.raises(ValueError, match="no flight-log row"):
        join_detections([rec(3.005, 1)], log, eph)
    with pytest.raises(ValueError, match="one value per log row"):
        join_detections(recs, log, eph[:-1])


def test_score_flight_on_a_synthetic_flight() -> None:
    # take-off at 2 s, ignition at -10 s; fire detections at 3 s and 5 s on track 2
    log = synthetic_log()
    recs = (
        rec(1.0, 1, True),
        rec(3.0, 2, true_ne=(110.0, 5.0), reported_ne=(111.0, 7.0)),
        rec(5.0, 2, true_ne=(110.0, 5.0), reported_ne=(111.0, 8.0)),
    )
    flight = Flight(log, recs, np.full(log["time_s"].shape, 0.3), 10.0, 0.5, True, -10.0)
    # hovering at (100, 0) 40 m up, heading north: a 33.137 m (east-west) x 25.222 m
    # (north-south) footprint, entirely inside n 0..200, e -50..50 (20 000 m^2):
    # 33.137 x 25.222 / 20 000 = 0.041789
    area = box(0.0, -50.0, 200.0, 50.0)
    r = score_flight("degraded", 7, flight, area, 0.9, [box(90.0, -10.0, 110.0, 10.0)])
    assert (r.first_detection_after_takeoff_s, r.first_detection_after_ignition_s) == (1.0, 13.0)
    assert (r.first_confirmed_after_takeoff_s, r.first_confirmed_after_ignition_s) == (3.0, 15.0)
    assert (r.detections, r.false_alarms, r.tracks, r.false_tracks) == (2, 1, 1, 0)
    assert r.error.mean_m == pytest.approx(0.5 * (math.sqrt(5.0) + math.sqrt(10.0)))
    assert r.error_in_degraded.count == 2 and r.error_outside_degraded.count == 0
    assert r.residual.max_m == pytest.approx(1.0)  # (1, 3) - (1, 2)
    across = 80.0 * math.tan(math.radians(22.5))
    along = 80.0 * math.tan(math.radians(17.5))
    assert r.coverage_achieved == pytest.approx(across * along / 20_000.0, rel=1e-9)
    assert r.coverage_planned == 0.9
    assert r.to_json()["error"]["count"] == 2

    s = summarize_variant("degraded", [r, replace(r, seed=8, tracks=3)], r_err(), r_err())
    assert s.runs == 2 and s.tracks_per_run == 2.0
    assert s.error.mean_m == pytest.approx(2.0)  # pooled [1, 2, 3]
    table = format_table([s])
    assert "detection error mean, m" in table and "2.00" in table


def r_err() -> np.ndarray:
    return np.array([1.0, 2.0, 3.0])


TOML = """name = "x"

[[gps_degraded]]
name = "strip"
polygon_ne_m = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
extra_error_m = 2.5

[wind]
speed_m_s = 4.0
  [[ gps_degraded ]]
name = "second"
"""


def test_strip_degraded_tables_keeps_everything_else() -> None:
    assert strip_degraded_tables(TOML) == 'name = "x"\n\n[wind]\nspeed_m_s = 4.0\n'


def test_open_variant_is_the_shipped_scenario_without_its_strip(tmp_path: Path) -> None:
    path = demo_scenario_path()
    shipped = load_scenario(path)
    assert len(shipped.degraded_areas) == 1
    sc, written = open_variant(shipped, path, tmp_path)
    assert sc == replace(shipped, degraded_areas=())
    assert load_scenario(written) == sc


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (("--runs", "0"), "--runs"),
        (("--seeds", "1", "-2"), "--seeds"),
        (("--variants", "open,foggy"), "--variants"),
        (("--max-sim-s", "5"), "--max-sim-s"),
    ],
)
def test_bad_arguments_name_the_flag(argv: tuple[str, ...], flag: str, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=flag):
        run(_args(*argv, "--out", str(tmp_path)))


def test_thirty_seconds_of_the_survey_flight(tmp_path: Path) -> None:
    # auto-start arms and takes off within a few seconds; the estimate's eph is kept for
    # every flight-log row (0 before the EKF is aided, positive in the air); not landed
    # after 30 s
    path = demo_scenario_path()
    f = fly(load_scenario(path), path, demo_plan_path(), 0, max_sim_s=30.0, log_dir=tmp_path)
    assert not f.landed
    assert f.sim_s == pytest.approx(30.0)
    assert f.est_eph_m.shape == f.log["time_s"].shape
    t_air = takeoff_time_s(f.log)
    assert 0.0 < t_air < 15.0
    air = f.log["time_s"] >= t_air
    assert np.all(np.isfinite(f.est_eph_m)) and np.all(f.est_eph_m[air] > 0.0)
    assert f.ignition_s == 0.0
    assert (tmp_path / "flight_log.npz").is_file() and (tmp_path / "run.json").is_file()


def test_the_stack_logs_no_truth_and_the_join_reproduces_the_scores(tmp_path: Path) -> None:
    # 150 s of the survey: the fire comes into view at ~139 s (seed 0). The stack's
    # detections.csv has no truth column; the simulator's detections_truth.csv has them;
    # joined from the files they give the same records and figures as in memory.
    path = demo_scenario_path()
    f = fly(load_scenario(path), path, demo_plan_path(), 0, max_sim_s=150.0, log_dir=tmp_path)
    assert len(f.records) > 0 and any(not r.false_alarm for r in f.records)
    header = (tmp_path / "detections.csv").read_text().splitlines()[0].split(",")
    assert header == list(CSV_COLUMNS)
    assert not set(header) & {"false_alarm", "true_n_m", "true_e_m"}
    truth_header = (tmp_path / "detections_truth.csv").read_text().splitlines()[0]
    assert truth_header.split(",") == list(TRUTH_COLUMNS)
    joined = load_scored(tmp_path)
    assert tuple(joined) == f.records
    area = box(100.0, -400.0, 300.0, -200.0)
    mem = score_flight("degraded", 0, f, area, 1.0, [])
    disk = score_flight("degraded", 0, replace(f, records=tuple(joined)), area, 1.0, [])
    assert mem == disk and mem.error.count == mem.detections > 0
    # the report reads the same errors through its own join
    dets = load_inputs(tmp_path).detections
    assert dets is not None and dets.has_truth
    g = join_detections(f.records, f.log, f.est_eph_m)
    assert np.sort(dets.error_m[~dets.false_alarm]) == pytest.approx(np.sort(g.error_m))

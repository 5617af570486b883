"""Fire geolocation from the vehicle's own estimate (round trip through the simulator's
camera, estimate errors carried into reported positions, hand-computed error budget) and
the detection tracker / CSV. The stack side sees only CameraFrame measurements."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.lib.rotation import quat_from_euler
from autopilot.msg.camera import CameraFrame, GimbalAttitude, HotSpot
from autopilot.msg.estimate import Estimate
from autopilot.payload.fire_detection import (
    CSV_COLUMNS,
    DetectionRecord,
    DetectionTracker,
    FireMergedEvent,
    NewFireEvent,
    geolocate,
    load_detections_csv,
    save_detections_csv,
)
from autopilot.payload.geolocation import CameraPose
from sim.thermal_camera import CameraPose as TruePose
from sim.thermal_camera import (
    HotSpotTruth,
    ThermalCameraParams,
    capture_frame,
    ground_to_pixel,
    pixel_to_ground,
    split_frame,
)
from sim.thermal_camera import camera_pose as true_camera_pose

CAM = ThermalCameraParams(false_alarms_per_frame=0.0)
INFO = CAM.info()
"""The stack's description of the same camera."""
DEG = math.pi / 180.0
ORIGIN = PX4_SITL_HOME


class FakeFire:
    def __init__(self, rows: list[tuple[float, float, float, float]]) -> None:
        self.cells = np.array(rows, dtype=np.float64).reshape(-1, 4)

    @property
    def cell_size_m(self) -> float:
        return 5.0

    def burning_cells_in(
        self, n_min_m: float, n_max_m: float, e_min_m: float, e_max_m: float, t_s: float
    ) -> npt.NDArray[np.float64]:
        c = self.cells
        m = (c[:, 0] >= n_min_m) & (c[:, 0] <= n_max_m) & (c[:, 1] >= e_min_m)
        return c[m & (c[:, 1] <= e_max_m)]


def estimate(
    pos: tuple[float, float, float], roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0
) -> Estimate:
    q = quat_from_euler(roll, pitch, yaw)
    zero = (0.0, 0.0, 0.0)
    return Estimate(0, pos, zero, q, roll, pitch, yaw, zero, (0.0, 0.0, -9.81))


def gimbal(pitch_deg: float, yaw_deg: float = 0.0) -> GimbalAttitude:
    """The gimbal's report: encoder angles."""
    return GimbalAttitude(0, pitch_deg * DEG, yaw_deg * DEG)


def one_detection(
    pose: TruePose, n: float, e: float, gimbal_att: GimbalAttitude, seed: int = 0
) -> tuple[CameraFrame, tuple[HotSpotTruth, ...]]:
    """The simulator's frame of one burning cell at (n, e), split into measurement + truth."""
    fire = FakeFire([(n, e, 2000.0, 1000.0)])
    frame = capture_frame(CAM, pose, 0.0, fire, 12.5, np.random.default_rng(seed))
    assert len(frame.detections) == 1
    return split_frame(frame, 12_500_000, gimbal_att)


SPOT = HotSpot(320.0, 256.0, 700.0, 0.9)


# --- geolocation ----------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    roll=st.floats(-25 * DEG, 25 * DEG),
    pitch=st.floats(-25 * DEG, 25 * DEG),
    yaw=st.floats(-math.pi, math.pi),
    g_pitch=st.floats(-90.0, -40.0),
    g_yaw=st.floats(-180.0, 180.0),
    height=st.floats(10.0, 120.0),
    u=st.floats(5.0, 635.0),
    v=st.floats(5.0, 507.0),
)
def test_perfect_estimate_geolocates_the_fire_where_it_is(
    roll: float,
    pitch: float,
    yaw: float,
    g_pitch: float,
    g_yaw: float,
    height: float,
    u: float,
    v: float,
) -> None:
    # body roll and pitch do not enter: the gimbal holds the camera against the horizon.
    # Image corners descend >= ~20° here, so every pixel sees ground within 500 m.
    pos = (40.0, -25.0, -height)
    gs = gimbal(g_pitch, g_yaw)
    true_pose = true_camera_pose(pos, yaw, gs.yaw_rad, gs.pitch_rad)
    g = pixel_to_ground(u, v, CAM, true_pose, 0.0)
    assert g is not None
    frame, truth = one_detection(true_pose, g[0], g[1], gs)
    tracker = DetectionTracker(ORIGIN, confirm_count=1)
    events = tracker.process_frame(frame, estimate(pos, roll, pitch, yaw), INFO, 0.0)
    (rec,) = tracker.records
    assert (rec.reported_n_m, rec.reported_e_m) == pytest.approx(g, abs=1e-6)
    # the truth stays with the simulator, on the same key (frame time, hot-spot index)
    (tru,) = truth
    assert (rec.time_s, rec.hot_spot) == (tru.time_s, tru.hot_spot) == (12.5, 0)
    assert (tru.true_n_m, tru.true_e_m) == g and not tru.false_alarm
    assert len(events) == 1 and events[0].track.count == 1


@settings(max_examples=30, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    g_pitch=st.floats(-90.0, -35.0),
    g_yaw=st.floats(-180.0, 180.0),
    u=st.floats(5.0, 635.0),
    v=st.floats(5.0, 507.0),
)
def test_estimate_3_m_north_moves_the_report_3_m_north(
    yaw: float, g_pitch: float, g_yaw: float, u: float, v: float
) -> None:
    # same heading and height, flat ground: the ray is translated, so is its ground hit
    pos = (0.0, 0.0, -60.0)
    gs = gimbal(g_pitch, g_yaw)
    true_pose = true_camera_pose(pos, yaw, gs.yaw_rad, gs.pitch_rad)
    g = pixel_to_ground(u, v, CAM, true_pose, 0.0)
    assert g is not None
    frame, _ = one_detection(true_pose, g[0], g[1], gs)
    tracker = DetectionTracker(ORIGIN)
    tracker.process_frame(frame, estimate((3.0, 0.0, -60.0), yaw=yaw), INFO, 0.0)
    (rec,) = tracker.records
    assert rec.reported_n_m - g[0] == pytest.approx(3.0, abs=1e-6)
    assert rec.reported_e_m - g[1] == pytest.approx(0.0, abs=1e-6)


def test_heading_error_moves_an_oblique_detection_sideways() -> None:
    # gimbal -45° at 50 m: the image centre sees the ground 50 / tan45° = 50 m ahead (north).
    # A 2° heading error swings it on a 50 m circle: chord 2 * 50 * sin(1°) = 1.745 m
    true_pose = TruePose((0.0, 0.0, -50.0), 0.0, -45 * DEG)
    est_pose = CameraPose((0.0, 0.0, -50.0), 2 * DEG, -45 * DEG)
    g = geolocate(320.0, 256.0, INFO, est_pose, 0.0)
    assert pixel_to_ground(320.0, 256.0, CAM, true_pose, 0.0) == pytest.approx((50.0, 0.0))
    assert g is not None
    assert math.dist(g, (50.0, 0.0)) == pytest.approx(1.745, abs=1e-3)
    assert g[1] > 0  # heading to the right -> east


def test_height_error_matters_only_off_nadir() -> None:
    # estimate 2 m too high (52 m): nadir centre -> no error; at -45° the hit moves out by
    # dh / tan(45°) = 2 m (52 m ahead instead of 50)
    center = (320.0, 256.0)
    nad = geolocate(*center, INFO, CameraPose((0.0, 0.0, -52.0), 0.0, -90 * DEG), 0.0)
    obl = geolocate(*center, INFO, CameraPose((0.0, 0.0, -52.0), 0.0, -45 * DEG), 0.0)
    assert nad == pytest.approx((0.0, 0.0), abs=1e-9)
    assert obl == pytest.approx((52.0, 0.0))
    # 70 m above home over ground 20 m up is 50 m above it: the hit is 50 m ahead
    raised = geolocate(*center, INFO, CameraPose((0.0, 0.0, -70.0), 0.0, -45 * DEG), 20.0)
    assert raised == pytest.approx((50.0, 0.0))


def test_unlocatable_detections_are_counted_not_recorded() -> None:
    pose = TruePose((0.0, 0.0, -50.0), 0.0, -90 * DEG)
    frame, _ = one_detection(pose, 0.0, 0.0, gimbal(-90))
    tracker = DetectionTracker(ORIGIN)
    # the estimate puts the vehicle 1 m under the ground: no ray can meet it
    assert tracker.process_frame(frame, estimate((0.0, 0.0, 1.0)), INFO, 0.0) == []
    assert tracker.unlocated == 1 and tracker.records == []
    # beyond max range under the estimate: a level ray grazing to 2 km is refused
    far = CameraPose((0.0, 0.0, -50.0), 0.0, -1 * DEG)
    assert geolocate(320.0, 256.0, INFO, far, 0.0) is None


def test_reported_lat_lon_alt_use_the_home_origin_and_ground_height() -> None:
    tracker = DetectionTracker(ORIGIN, confirm_count=1)
    tracker.add(5.0, 0, SPOT, 100.0, -50.0, ground_up_m=12.0)
    (rec,) = tracker.records
    assert ORIGIN.to_ned(rec.reported_lat_deg, rec.reported_lon_deg, rec.reported_alt_m) == (
        pytest.approx((100.0, -50.0, -12.0), abs=1e-6)
    )
    assert rec.reported_alt_m == pytest.approx(488.0 + 12.0)
    # 100 m north at 47.4°: meridian radius ~6.3699e6 m -> 100 / 6.3699e6 rad = 8.995e-4°
    assert rec.reported_lat_deg - ORIGIN.lat_deg == pytest.approx(8.995e-4, abs=2e-7)


# --- tracker --------------------------------------------------------------------------------


def test_tracker_links_within_radius_and_separates_beyond() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    assert tr.add(1.0, 0, SPOT, 0.0, 0.0, 0.0) is None  # tentative
    ev = tr.add(1.5, 0, SPOT, 10.0, 0.0, 0.0)  # 10 m from (0, 0): links, confirms
    assert ev is not None and ev.time_s == 1.5
    assert (ev.track.track_id, ev.track.count, ev.track.n_m, ev.track.e_m) == (1, 2, 5.0, 0.0)
    assert (ev.track.first_seen_s, ev.track.last_seen_s) == (1.0, 1.5)
    assert tr.add(2.0, 0, SPOT, 26.0, 0.0, 0.0) is None  # 16 m from (10, 0): new
    assert tr.add(2.5, 0, SPOT, 8.0, 1.0, 0.0) is None  # joins 1 again: no new event
    tracks = tr.tracks
    assert [(t.track_id, t.count, t.confirmed) for t in tracks] == [(1, 3, True), (2, 1, False)]
    assert (tracks[0].n_m, tracks[0].e_m) == pytest.approx((6.0, 1.0 / 3.0))  # (0+10+8)/3
    assert (tracks[0].last_n_m, tracks[0].last_e_m) == (8.0, 1.0)
    assert [r.track_id for r in tr.records] == [1, 1, 2, 1]
    assert tr.confirmed_tracks == (tracks[0],)


def test_a_fire_wider_than_the_radius_stays_one_track() -> None:
    # a 100 m line of detections 10 m apart: each is 10 m from the previous one, so all
    # link (the old mean-based tracker made a new track whenever the mean fell 15 m behind)
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    events = [tr.add(0.5 * k, 0, SPOT, 10.0 * k, 0.0, 0.0) for k in range(11)]
    assert [ev is not None for ev in events] == [False, True] + [False] * 9  # announced once
    (only,) = tr.tracks
    assert (only.track_id, only.count, only.n_m) == (1, 11, pytest.approx(50.0))  # 550 / 11
    assert {r.track_id for r in tr.records} == {1}


def test_linking_is_by_the_nearest_detection_not_the_mean() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=1)
    tr.add(0.0, 0, SPOT, 0.0, 0.0, 0.0)
    tr.add(0.1, 0, SPOT, 0.0, 14.0, 0.0)  # 14 m: track 1, mean now (0, 7)
    tr.add(0.2, 0, SPOT, 0.0, 28.0, 0.0)  # 21 m from the mean, 14 m from (0, 14)
    assert [(t.track_id, t.count) for t in tr.tracks] == [(1, 3)]
    tr.add(0.3, 0, SPOT, 0.0, 43.5, 0.0)  # 15.5 m from (0, 28): beyond, new
    assert [(t.track_id, t.count) for t in tr.tracks] == [(1, 3), (2, 1)]


def test_a_detection_between_two_tracks_merges_them_into_the_older() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    tr.add(1.0, 0, HotSpot(320.0, 256.0, 600.0, 0.5), 0.0, 0.0, 0.0)
    tr.add(2.0, 0, HotSpot(320.0, 256.0, 700.0, 0.6), 0.0, 4.0, 0.0)  # 1
    tr.add(3.0, 0, HotSpot(320.0, 256.0, 900.0, 0.7), 0.0, 24.0, 0.0)  # 2
    ev = tr.add(4.0, 0, HotSpot(320.0, 256.0, 800.0, 0.95), 0.0, 30.0, 0.0)
    assert ev is not None and ev.track.track_id == 2  # 6 m from (0, 24): track 2 confirms
    assert [(t.track_id, t.count) for t in tr.tracks] == [(1, 2), (2, 2)]
    # (0, 14): 10 m from (0, 4) of track 1 and 10 m from (0, 24) of track 2 -> one track 1;
    # both were confirmed, so no new event
    assert tr.add(5.0, 0, SPOT, 0.0, 14.0, 0.0) is None
    (t,) = tr.tracks
    assert (t.track_id, t.count, t.confirmed) == (1, 5, True)
    assert (t.n_m, t.e_m) == pytest.approx((0.0, 14.4))  # (0 + 4 + 24 + 30 + 14) / 5
    assert (t.first_seen_s, t.last_seen_s) == (1.0, 5.0)
    assert (t.last_n_m, t.last_e_m) == (0.0, 14.0)  # the linking detection
    assert (t.max_temperature_k, t.max_confidence) == (900.0, 0.95)
    assert [r.track_id for r in tr.records] == [1] * 5  # track 2's rows rewritten
    assert tr.merges == 1
    # a later detection near track 2's old points joins 1; id 2 is never used again
    tr.add(6.0, 0, SPOT, 0.0, 40.0, 0.0)  # 10 m from (0, 30)
    tr.add(7.0, 0, SPOT, 90.0, 0.0, 0.0)  # nowhere near: a new id, 3
    assert [t.track_id for t in tr.tracks] == [1, 3]


def test_a_merge_keeps_the_confirmed_id_and_confirms_once() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    tr.add(1.0, 0, SPOT, 0.0, 0.0, 0.0)  # 1: tentative
    tr.add(2.0, 0, SPOT, 0.0, 20.0, 0.0)  # 2
    assert tr.add(2.5, 0, SPOT, 0.0, 25.0, 0.0) is not None  # 2 confirmed
    # (0, 10) links the tentative 1 with the announced 2: the heard id 2 survives
    assert tr.add(3.0, 0, SPOT, 0.0, 10.0, 0.0) is None
    assert [(t.track_id, t.count) for t in tr.tracks] == [(2, 4)]
    # two tentative tracks linked by a third detection: 3 detections, confirmed once, as
    # the older id
    tr.add(4.0, 0, SPOT, 100.0, 0.0, 0.0)  # 3
    tr.add(4.1, 0, SPOT, 100.0, 20.0, 0.0)  # 4
    ev = tr.add(4.2, 0, SPOT, 100.0, 10.0, 0.0)
    assert ev is not None and (ev.track.track_id, ev.track.count) == (3, 3)
    assert [t.track_id for t in tr.confirmed_tracks] == [2, 3]


def test_events_of_tracks_merged_later_in_the_same_frame_are_dropped() -> None:
    # one nadir frame from 50 m: detections at ground (0, 0), (0, 1) [track 1 confirms],
    # (0, 30), (0, 31) [track 2 confirms], then (0, 15.5): 14.5 m from (0, 1) and from
    # (0, 30) -> links both into 1; track 2's event is dropped, it was never reported
    pose = TruePose((0.0, 0.0, -50.0), 0.0, -90 * DEG)
    spots = []
    for n, e in [(0.0, 0.0), (0.0, 1.0), (0.0, 30.0), (0.0, 31.0), (0.0, 15.5)]:
        px = ground_to_pixel(n, e, 0.0, CAM, pose)
        assert px is not None
        spots.append(HotSpot(px[0], px[1], 700.0, 0.9))
    frame = CameraFrame(0, gimbal(-90), tuple(spots))
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    events = tr.process_frame(frame, estimate((0.0, 0.0, -50.0)), INFO, 0.0)
    assert [ev.track.track_id for ev in events] == [1]
    assert [(t.track_id, t.count) for t in tr.tracks] == [(1, 5)]


def nadir_frame(t_us: int, ground_ne: list[tuple[float, float]]) -> CameraFrame:
    """A nadir frame from 50 m over (0, 0) whose hot spots lie at the given ground points."""
    pose = TruePose((0.0, 0.0, -50.0), 0.0, -90 * DEG)
    spots = []
    for n, e in ground_ne:
        px = ground_to_pixel(n, e, 0.0, CAM, pose)
        assert px is not None
        spots.append(HotSpot(px[0], px[1], 700.0, 0.9))
    return CameraFrame(t_us, gimbal(-90), tuple(spots))


def test_confirmation_needs_detections_from_distinct_frames() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2, confirm_frames=3)
    est = estimate((0.0, 0.0, -50.0))
    # three hot spots in one frame: 3 detections but 1 frame, not confirmed
    assert (
        tr.process_frame(nadir_frame(0, [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]), est, INFO, 0.0) == []
    )
    assert tr.process_frame(nadir_frame(500_000, [(0.5, 0.5)]), est, INFO, 0.0) == []
    (ev,) = tr.process_frame(nadir_frame(1_000_000, [(0.0, 0.5)]), est, INFO, 0.0)
    assert isinstance(ev, NewFireEvent) and (ev.track.track_id, ev.track.count) == (1, 5)
    assert tr.announced == [(1.0, 1)]
    assert ev.track.recent_spread_m == pytest.approx(
        math.sqrt(np.mean([(n - 0.3) ** 2 + (e - 0.4) ** 2 for n, e in
                           [(0, 0), (1, 0), (0, 1), (0.5, 0.5), (0, 0.5)]])), abs=0.05)  # fmt: skip
    # two tentative tracks of one frame each, linked by a third frame's detection: their
    # frames add up (3 distinct), so the merged track confirms as the older id
    tr2 = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2, confirm_frames=3)
    assert tr2.process_frame(nadir_frame(0, [(0.0, -10.0)]), est, INFO, 0.0) == []
    assert tr2.process_frame(nadir_frame(500_000, [(0.0, 10.0)]), est, INFO, 0.0) == []
    (ev2,) = tr2.process_frame(nadir_frame(1_000_000, [(0.0, 0.0)]), est, INFO, 0.0)
    assert isinstance(ev2, NewFireEvent) and ev2.track.track_id == 1
    assert tr2.merge_log == []  # nothing announced was merged: the ground heard only 1


def test_the_confirming_frames_must_come_close_together() -> None:
    # a false alarm that recurs at the same spot once a minute never confirms; a fire
    # seen in 3 of 4 consecutive frames (2 Hz) does
    tr = DetectionTracker(ORIGIN, confirm_count=2, confirm_frames=3, confirm_window_s=1.6)
    assert all(tr.add(60.0 * k, 0, SPOT, 0.0, float(k), 0.0) is None for k in range(5))
    assert tr.confirmed_tracks == ()
    assert tr.add(300.0, 0, SPOT, 0.0, 1.0, 0.0) is None
    assert tr.add(300.5, 0, SPOT, 0.0, 1.0, 0.0) is None  # frames 300.0, 300.5: two
    ev = tr.add(301.5, 0, SPOT, 0.0, 2.0, 0.0)  # 300.0 .. 301.5 holds three: confirmed
    assert ev is not None and ev.track.count == 8
    with pytest.raises(ValueError):
        DetectionTracker(ORIGIN, confirm_window_s=-1.0)


def test_a_would_be_new_track_near_a_reported_fire_joins_it() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2, same_fire_radius_m=50.0)
    assert tr.add(0.0, 0, SPOT, 0.0, 0.0, 0.0) is None
    assert tr.add(0.5, 0, SPOT, 0.0, 5.0, 0.0) is not None  # fire 1
    # another part of the same burning ring, 25 m from fire 1's nearest detection
    assert tr.add(1.0, 0, SPOT, 0.0, 30.0, 0.0) is None  # tentative track 2
    assert tr.add(1.5, 0, SPOT, 0.0, 32.0, 0.0) is None  # would confirm: joins 1 instead
    assert [(t.track_id, t.count) for t in tr.tracks] == [(1, 4)]
    assert [r.track_id for r in tr.records] == [1, 1, 1, 1] and tr.joined == 1
    assert tr.merge_log == []  # the ground station never heard of 2
    # 60 m from every detection of fire 1: a fire of its own
    tr.add(2.0, 0, SPOT, 0.0, 92.0, 0.0)
    assert tr.add(2.5, 0, SPOT, 0.0, 95.0, 0.0) is not None
    assert [t.track_id for t in tr.confirmed_tracks] == [1, 3]


def test_a_merge_of_announced_tracks_is_an_event_naming_the_merged_ids() -> None:
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    est = estimate((0.0, 0.0, -50.0))
    (a,) = tr.process_frame(nadir_frame(0, [(0.0, -15.0), (0.0, -14.0)]), est, INFO, 0.0)
    (b,) = tr.process_frame(nadir_frame(500_000, [(0.0, 15.0), (0.0, 14.0)]), est, INFO, 0.0)
    assert (a.track.track_id, b.track.track_id) == (1, 2)
    # (0, 0): 14 m from (0, -14) and from (0, 14): one fire, id 1 survives, 2 is told gone
    (m,) = tr.process_frame(nadir_frame(1_000_000, [(0.0, 0.0)]), est, INFO, 0.0)
    assert isinstance(m, FireMergedEvent)
    assert (m.time_s, m.track.track_id, m.merged_ids, m.track.count) == (1.0, 1, (2,), 5)
    assert tr.merge_log == [(1.0, 1, (2,))]
    assert tr.announced == [(0.0, 1), (0.5, 2)]
    assert [t.track_id for t in tr.tracks] == [1]


def test_the_reported_position_is_the_mean_of_the_last_seconds() -> None:
    # window 10 s: at t = 30 the detections of t >= 20 count
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=1, recent_window_s=10.0)
    for k in range(7):  # a front moving 10 m north every 5 s: (0, 0) at t 0 .. (60, 0) at t 30
        tr.add(5.0 * k, 0, SPOT, 10.0 * k, 0.0, 0.0)
    (t,) = tr.tracks
    assert t.n_m == pytest.approx(30.0)  # (0 + 10 + ... + 60) / 7: the centroid
    assert (t.recent_n_m, t.recent_e_m) == pytest.approx((50.0, 0.0))  # (40 + 50 + 60) / 3
    assert (t.last_n_m, t.last_e_m) == (60.0, 0.0)
    lat, lon, _ = ORIGIN.to_geodetic(50.0, 0.0, 0.0)
    assert (t.lat_deg, t.lon_deg) == pytest.approx((lat, lon), abs=1e-9)


def test_a_merge_keeps_the_recent_detections_of_both() -> None:
    # window 10 s. Track 1: (0, 0) t 0, (0, 5) t 12; track 2: (0, 25) t 13, (0, 30) t 14;
    # (0, 15) at t 25 links them: recent = t >= 15 -> only itself; at t 20 it would be all
    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=1, recent_window_s=10.0)
    for t_s, e in [(0.0, 0.0), (12.0, 5.0), (13.0, 25.0), (14.0, 30.0)]:
        tr.add(t_s, 0, SPOT, 0.0, e, 0.0)
    tr.add(20.0, 0, SPOT, 0.0, 15.0, 0.0)
    (t,) = tr.tracks
    # t >= 10: (0, 5) t 12, (0, 25) t 13, (0, 30) t 14, (0, 15) t 20 -> e = 75 / 4
    assert t.recent_e_m == pytest.approx(18.75)
    assert t.e_m == pytest.approx(15.0)  # 75 / 5


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-60.0, 60.0), st.floats(-60.0, 60.0)), min_size=1, max_size=40))
def test_tracks_are_the_connected_components_of_the_radius_graph(
    points: list[tuple[float, float]],
) -> None:
    # whatever the order, two detections share a track iff a chain of detections each
    # within 15 m of the next joins them (scipy's connected components is the reference)
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial.distance import cdist

    tr = DetectionTracker(ORIGIN, merge_radius_m=15.0, confirm_count=2)
    for k, (n, e) in enumerate(points):
        tr.add(float(k), 0, SPOT, n, e, 0.0)
    xy = np.array(points)
    _, labels = connected_components(cdist(xy, xy) <= 15.0, directed=False)
    ids = [r.track_id for r in tr.records]
    for a in range(len(points)):
        for b in range(len(points)):
            assert (ids[a] == ids[b]) == (labels[a] == labels[b])
    # the ids in the records are exactly the live tracks, and the counts add up
    live = {t.track_id: t.count for t in tr.tracks}
    assert set(ids) == set(live)
    assert sum(live.values()) == len(points)
    assert all(t.confirmed == (t.count >= 2) for t in tr.tracks)


def test_tracker_decides_without_truth() -> None:
    # what a hot spot really is never reaches the tracker: two hot spots at nearby reported
    # places merge (a false alarm there would too); the records keep only the join key
    tr = DetectionTracker(ORIGIN, confirm_count=2)
    tr.add(0.0, 0, SPOT, 0.0, 0.0, 0.0)
    ev = tr.add(0.5, 3, SPOT, 1.0, 1.0, 0.0)
    assert ev is not None
    assert [(r.time_s, r.hot_spot) for r in tr.records] == [(0.0, 0), (0.5, 3)]
    names = {f.name for f in fields(DetectionRecord)}
    assert not names & {"false_alarm", "true_n_m", "true_e_m"}


def test_tracker_refuses_bad_configuration() -> None:
    with pytest.raises(ValueError):
        DetectionTracker(ORIGIN, merge_radius_m=0.0)
    with pytest.raises(ValueError):
        DetectionTracker(ORIGIN, confirm_count=0)


# --- CSV ------------------------------------------------------------------------------------


def test_detections_csv_has_exactly_the_report_columns_and_round_trips(tmp_path: Path) -> None:
    tr = DetectionTracker(ORIGIN, confirm_count=1)
    tr.add(1.25, 0, SPOT, 11.5, 19.0, 0.0)
    tr.add(2.5, 4, SPOT, -40.0, 3.0, 0.0)
    path = save_detections_csv(tmp_path / "detections.csv", tr.records)
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].split(",") == [
        "time_s",
        "hot_spot",
        "reported_n_m",
        "reported_e_m",
        "reported_lat_deg",
        "reported_lon_deg",
        "reported_alt_m",
        "confidence",
        "temperature_k",
        "track_id",
    ]
    assert list(CSV_COLUMNS) == lines[0].split(",")
    assert lines[1].split(",")[1] == "0" and lines[1].split(",")[9:] == ["1"]
    assert lines[2].split(",")[1] == "4" and lines[2].split(",")[9:] == ["2"]
    back = load_detections_csv(path)
    assert back == tr.records
    assert back[1].hot_spot == 4 and back[1].reported_n_m == -40.0


def test_ground_to_pixel_behind_camera_is_none() -> None:
    pose = TruePose((0.0, 0.0, -50.0), 0.0, -10 * DEG)
    assert ground_to_pixel(-100.0, 0.0, 0.0, CAM, pose) is None

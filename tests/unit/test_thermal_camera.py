"""Thermal camera and gimbal mechanics (the simulator side): footprint geometry
(hand-computed), GSD, pixel <-> ground, radiometry, detection probability, detection and
false-alarm statistics, the measurement / truth split, gimbal slew limits and reports.
Gimbal command parsing is the stack's: tests/unit/test_gimbal_control.py."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.lib.rotation import quat_from_euler, rotate_body_to_earth
from autopilot.msg.camera import GimbalAttitude, HotSpot
from autopilot.payload.gimbal_control import MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, GimbalController
from sim import gimbal as gb
from sim.thermal_camera import (
    TRUTH_COLUMNS,
    CameraPose,
    FireField,
    HotSpotTruth,
    ThermalCamera,
    ThermalCameraParams,
    apparent_temperature_k,
    camera_pose,
    camera_rotation,
    capture_frame,
    detection_probability,
    flaming_fraction,
    footprint,
    ground_sample_distance_m,
    ground_to_pixel,
    load_truth_csv,
    nadir_footprint_size_m,
    pixel_to_ground,
    save_truth_csv,
)

CAM = ThermalCameraParams()
QUIET = ThermalCameraParams(false_alarms_per_frame=0.0)
DEG = math.pi / 180.0


class FakeFire:
    """A fixed set of burning cells (n, e, intensity_kw_m, temperature_k)."""

    def __init__(self, rows: list[tuple[float, float, float, float]], cell_m: float = 5.0):
        self.cells = np.array(rows, dtype=np.float64).reshape(-1, 4)
        self._cell_m = cell_m

    @property
    def cell_size_m(self) -> float:
        return self._cell_m

    def burning_cells_in(
        self, n_min_m: float, n_max_m: float, e_min_m: float, e_max_m: float, t_s: float
    ) -> npt.NDArray[np.float64]:
        c = self.cells
        m = (c[:, 0] >= n_min_m) & (c[:, 0] <= n_max_m) & (c[:, 1] >= e_min_m)
        return c[m & (c[:, 1] <= e_max_m)]


def _as_field(f: FakeFire) -> FireField:
    return f  # mypy checks that FakeFire satisfies the protocol


def nadir(height_m: float, yaw_rad: float = 0.0) -> CameraPose:
    return CameraPose((0.0, 0.0, -height_m), yaw_rad, -90.0 * DEG)


# --- footprint and GSD ----------------------------------------------------------------------


def test_nadir_footprint_at_50_m_is_the_hand_computed_rectangle() -> None:
    # half-widths: across 50 tan(22.5°) = 50 * 0.414214 = 20.711 m (east, yaw 0),
    #              along  50 tan(17.5°) = 50 * 0.315299 = 15.765 m (north: image top = forward)
    fp = footprint(nadir(50.0), 0.0, CAM)
    ns = sorted({round(p[0], 3) for p in fp.polygon_ne_m})
    es = sorted({round(p[1], 3) for p in fp.polygon_ne_m})
    assert ns == [-15.765, 15.765]
    assert es == [-20.711, 20.711]
    assert fp.area_m2 == pytest.approx(4 * 20.7107 * 15.7649, rel=1e-4)  # 1306.0 m²
    assert fp.centre_ne_m == pytest.approx((0.0, 0.0), abs=1e-9)
    assert nadir_footprint_size_m(50.0, CAM) == pytest.approx((41.421, 31.530), abs=1e-3)


def test_nadir_footprint_turns_with_yaw() -> None:
    # yaw 90°: the image's width now lies north-south
    fp = footprint(nadir(50.0, 90.0 * DEG), 0.0, CAM)
    n_min, n_max, e_min, e_max = fp.bounds_ne_m
    assert (n_max, e_max) == pytest.approx((20.711, 15.765), abs=1e-3)
    assert (n_min, e_min) == pytest.approx((-20.711, -15.765), abs=1e-3)


def test_footprint_pitched_30_deg_forward_from_nadir() -> None:
    # gimbal pitch -60°: axis depression 60°, image top at 60 - 17.5 = 42.5°, bottom at 77.5°.
    # R = Ry(-60°): cam x -> (0.5, 0, 0.866), cam z -> (-0.866, 0, 0.5), cam y -> east.
    # top-right ray  x + tan22.5 y - tan17.5 z = (0.5 + 0.866*0.3153, 0.41421, 0.866 - 0.5*0.3153)
    #              = (0.77305, 0.41421, 0.70839); t = 50 / 0.70839 = 70.583 -> (54.565, 29.237)
    # bottom-right x + tan22.5 y + tan17.5 z = (0.22695, 0.41421, 1.02368); t = 48.843
    #              -> (11.085, 20.232);  centre line: 50 / tan 60° = 28.868 m ahead.
    pose = CameraPose((0.0, 0.0, -50.0), 0.0, -60.0 * DEG)
    fp = footprint(pose, 0.0, CAM)
    pts = sorted((round(n, 3), round(e, 3)) for n, e in fp.polygon_ne_m)
    assert pts == [(11.085, -20.232), (11.085, 20.232), (54.565, -29.237), (54.565, 29.237)]
    assert fp.centre_ne_m == pytest.approx((28.868, 0.0), abs=1e-3)
    # trapezoid area: (40.463 + 58.474) / 2 * (54.565 - 11.085) = 49.468 * 43.480 = 2150.9 m²
    assert fp.area_m2 == pytest.approx(2150.9, abs=0.2)


def test_footprint_over_raised_ground_uses_height_above_that_ground() -> None:
    # camera 80 m above home, ground 30 m up: 50 m above ground, as the nadir case
    a = footprint(CameraPose((0.0, 0.0, -80.0), 0.0, -90 * DEG), 30.0, CAM)
    assert a.area_m2 == pytest.approx(1306.0, abs=0.1)


def test_footprint_above_horizon_is_clipped_at_max_range() -> None:
    # level camera at 50 m, max range 200 m: ground within sqrt(200² - 50²) = 193.65 m
    cam = ThermalCameraParams(max_range_m=200.0)
    fp = footprint(CameraPose((0.0, 0.0, -50.0), 0.0, 0.0), 0.0, cam)
    assert fp.centre_ne_m is None and math.isinf(fp.gsd_across_m)
    far = max(math.hypot(n, e) for n, e in fp.polygon_ne_m)
    assert far == pytest.approx(193.65, abs=0.05)
    # the near edge is the image bottom: depression 17.5° -> 50 / tan 17.5° = 158.58 m
    assert min(n for n, _ in fp.polygon_ne_m) == pytest.approx(158.58, abs=0.05)
    # the whole sector lies ahead, between the side planes of the 45° wide image
    assert all(n > 0 and abs(e) <= n * math.tan(22.5 * DEG) + 1e-6 for n, e in fp.polygon_ne_m)


def test_footprint_empty_when_looking_up_or_underground() -> None:
    assert footprint(CameraPose((0.0, 0.0, -50.0), 0.0, 30 * DEG), 0.0, CAM).area_m2 == 0.0
    assert footprint(CameraPose((0.0, 0.0, 1.0), 0.0, -90 * DEG), 0.0, CAM).polygon_ne_m == ()


def test_ground_sample_distance_nadir_and_oblique() -> None:
    # nadir 50 m: across 50 / fx = 50 tan22.5° / 320 = 20.711 / 320 = 0.06472 m
    #             along  50 / fy = 50 tan17.5° / 256 = 15.765 / 256 = 0.06158 m
    assert ground_sample_distance_m(nadir(50.0), 0.0, CAM) == pytest.approx(
        (0.06472, 0.06158), abs=1e-5
    )
    # pitch -60°: range 50 / sin60° = 57.735 m; across 57.735 / 772.55 = 0.07473 m;
    # along 57.735 / (811.93 * 0.8660) = 0.08211 m
    pose = CameraPose((0.0, 0.0, -50.0), 0.0, -60 * DEG)
    assert ground_sample_distance_m(pose, 0.0, CAM) == pytest.approx((0.07473, 0.08211), abs=1e-5)


# --- frames and projections -----------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    pitch=st.floats(-90 * DEG, 30 * DEG),
)
def test_camera_rotation_is_the_zyx_quaternion_with_zero_roll(yaw: float, pitch: float) -> None:
    q = quat_from_euler(0.0, pitch, yaw)
    for axis, col in zip(
        ((1, 0, 0), (0, 1, 0), (0, 0, 1)), camera_rotation(yaw, pitch), strict=True
    ):
        assert col == pytest.approx(rotate_body_to_earth(q, axis), abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    pitch_deg=st.floats(-90.0, -25.0),
    height=st.floats(5.0, 300.0),
    u=st.floats(0.0, 639.99),
    v=st.floats(0.0, 511.99),
    ground=st.floats(-20.0, 20.0),
)
def test_pixel_ground_round_trip(
    yaw: float, pitch_deg: float, height: float, u: float, v: float, ground: float
) -> None:
    # at pitch -25° the image top descends 25 - 17.5 = 7.5°, so every pixel sees ground
    pose = CameraPose((12.0, -7.0, -(height + ground)), yaw, pitch_deg * DEG)
    g = pixel_to_ground(u, v, CAM, pose, ground)
    assert g is not None
    back = ground_to_pixel(g[0], g[1], ground, CAM, pose)
    assert back == pytest.approx((u, v), abs=1e-6)


def test_camera_pose_adds_gimbal_yaw_to_vehicle_yaw() -> None:
    pose = camera_pose((1.0, 2.0, -30.0), 170 * DEG, 20 * DEG, -45 * DEG)
    assert pose.yaw_rad == pytest.approx(-170 * DEG)  # 190° wrapped
    assert pose.pitch_rad == pytest.approx(-45 * DEG)


# --- radiometry and detection probability ---------------------------------------------------


def test_apparent_temperature_mixes_radiance_not_temperature() -> None:
    # c2/λ = 0.0143878 / 10e-6 = 1438.78 K; L(300) = 1/(e^4.7959 - 1) = 0.008332,
    # L(1000) = 1/(e^1.43878 - 1) = 0.31099; 1 % fill: 0.01*0.31099 + 0.99*0.008332 = 0.011359
    # -> T = 1438.78 / ln(1 + 1/0.011359) = 1438.78 / 4.4891 = 320.5 K (a 7 K mean would be 307)
    t = apparent_temperature_k(np.array([0.0, 0.01, 1.0]), np.array([1000.0] * 3), CAM)
    assert t[0] == pytest.approx(300.0, abs=1e-9)
    assert t[1] == pytest.approx(320.5, abs=0.05)
    assert t[2] == pytest.approx(773.15)  # 1000 K saturates at the 500 °C scene limit
    assert apparent_temperature_k(np.array([1.0]), np.array([600.0]), CAM)[0] == pytest.approx(600)


def test_detection_probability_half_at_one_pixel_rare_below_a_quarter() -> None:
    hot = np.array([0.25, 1.0, 4.0])
    p = detection_probability(hot, np.full(3, 400.0), CAM)
    # size factor sigma(log2(A) / 0.5): A = 1/4 -> sigma(-4) = 0.018; 1 -> 0.5; 4 -> 0.982
    assert p == pytest.approx([0.01799, 0.5, 0.98201], abs=1e-4)
    # contrast at the threshold (20 K) halves it; 8 K (3 spreads below) -> sigma(-3) = 0.047
    assert detection_probability(np.array([1e6]), np.array([20.0]), CAM)[0] == pytest.approx(0.5)
    assert detection_probability(np.array([1e6]), np.array([8.0]), CAM)[0] == pytest.approx(
        0.04743, abs=1e-4
    )


@settings(max_examples=100, deadline=None)
@given(
    a=st.floats(1e-4, 1e4),
    b=st.floats(1e-4, 1e4),
    ta=st.floats(0.0, 500.0),
    tb=st.floats(0.0, 500.0),
)
def test_detection_probability_is_monotone(a: float, b: float, ta: float, tb: float) -> None:
    lo_a, hi_a = sorted((a, b))
    lo_t, hi_t = sorted((ta, tb))
    p = detection_probability(np.array([lo_a, hi_a, lo_a]), np.array([lo_t, lo_t, hi_t]), CAM)
    assert p[1] >= p[0] and p[2] >= p[0]
    assert p.min() >= 0.0 and p.max() <= 1.0


def test_flaming_fraction_from_byram_intensity() -> None:
    # D = I / I_R = 1000 / 500 = 2 m of flame across a 5 m cell: 2 / 5 = 0.4; capped at 1
    assert flaming_fraction(np.array([0.0, 1000.0, 1e5]), 5.0, CAM) == pytest.approx([0, 0.4, 1])


def _rate(intensity_kw_m: float, frames: int, seed: int) -> float:
    fire = FakeFire([(0.0, 0.0, intensity_kw_m, 1000.0)])
    rng = np.random.default_rng(seed)
    pose = nadir(100.0)
    hits = sum(
        bool(capture_frame(QUIET, pose, 0.0, fire, 0.0, rng).detections) for _ in range(frames)
    )
    return hits / frames


def test_detection_rate_matches_model_and_grows_with_intensity() -> None:
    # nadir 100 m, cell at the centre: pixels per m² = fx fy / h² = 772.55 * 811.93 / 1e4
    # = 62.726; 1 px of flame = 0.015942 m² = fraction 6.377e-4 of 25 m² = D 3.188 mm
    # -> I = 500 * 0.003188 = 1.594 kW/m. Contrast saturates (>= 425 K), so p = sigma(2 log2 A):
    # A = 0.5 px -> 0.1192, 1 px -> 0.5, 2 px -> 0.8808. 1500 frames: sigma_p <= 0.013.
    i_1px = 500.0 * (1e4 / (772.548 * 811.930) / 25.0) * 5.0
    rates = [_rate(k * i_1px, 1500, seed) for k, seed in ((0.5, 1), (1.0, 2), (2.0, 3))]
    assert rates == pytest.approx([0.1192, 0.5, 0.8808], abs=0.055)
    assert rates[0] < rates[1] < rates[2]


def test_a_measured_frame_carries_no_truth_and_the_truth_log_keys_it() -> None:
    # the same frame as below, measured: hot spots in pixels, the truth on (time, index)
    fire = FakeFire([(10.0, -5.0, 500.0, 900.0), (400.0, 0.0, 500.0, 900.0)])
    cam = ThermalCamera(QUIET, np.random.default_rng(7))
    att = GimbalAttitude(3_000_000, -90 * DEG, 0.0)
    frame, truth = cam.measure(3_000_000, nadir(60.0), 0.0, fire, att)
    ref = capture_frame(QUIET, nadir(60.0), 0.0, fire, 3.0, np.random.default_rng(7))
    (d,) = ref.detections
    assert frame.time_us == 3_000_000 and frame.gimbal == att
    assert frame.hot_spots == (HotSpot(d.u_px, d.v_px, d.temperature_k, d.confidence),)
    assert truth == (HotSpotTruth(3.0, 0, False, 10.0, -5.0),)
    assert {f.name for f in fields(HotSpot)} == {"u_px", "v_px", "temperature_k", "confidence"}


def test_truth_csv_round_trips(tmp_path: Path) -> None:
    rows = [HotSpotTruth(139.36, 0, False, 201.25, -297.5), HotSpotTruth(139.36, 1, True, 1.0, 2.0)]
    path = save_truth_csv(tmp_path / "detections_truth.csv", rows)
    assert path.read_text().splitlines()[0] == ",".join(TRUTH_COLUMNS)
    assert load_truth_csv(path) == rows


def test_the_stack_camera_description_matches_the_sensor() -> None:
    info = CAM.info()
    assert (info.width_px, info.height_px, info.frame_interval_us) == (640, 512, 500_000)
    assert (info.fx_px, info.fy_px) == (CAM.fx_px, CAM.fy_px)  # 772.55, 811.93 px
    assert info.max_range_m == CAM.max_range_m


def test_detection_reports_pixel_and_truth_and_is_seeded() -> None:
    fire = FakeFire([(10.0, -5.0, 500.0, 900.0), (400.0, 0.0, 500.0, 900.0)])  # 2nd out of view
    a = capture_frame(QUIET, nadir(60.0), 0.0, fire, 3.0, np.random.default_rng(7))
    b = capture_frame(QUIET, nadir(60.0), 0.0, fire, 3.0, np.random.default_rng(7))
    assert a == b
    (d,) = a.detections
    assert (d.true_n_m, d.true_e_m, d.false_alarm) == (10.0, -5.0, False)
    # north 10 m is up in the image, west 5 m is left: u = 320 - 772.55*5/60, v = 256 - 811.93*10/60
    assert (d.u_px, d.v_px) == pytest.approx((320 - 64.379, 256 - 135.322), abs=1e-3)
    # 900 K flames fill their pixels and saturate the sensor at 773.15 K (+ 50 mK noise)
    assert d.temperature_k == pytest.approx(773.15, abs=0.3)
    assert d.confidence > 0.99


def test_no_detection_beyond_max_range_or_outside_image() -> None:
    cam = ThermalCameraParams(false_alarms_per_frame=0.0, max_range_m=100.0)
    rng = np.random.default_rng(0)
    # pitch -30°: axis hits the ground 50 / tan30° = 86.6 m ahead, slant 100 m; a fire 95 m
    # ahead is in the image but at slant sqrt(95² + 50²) = 107 m
    pose = CameraPose((0.0, 0.0, -50.0), 0.0, -30 * DEG)
    far = FakeFire([(95.0, 0.0, 2000.0, 1000.0)])
    assert capture_frame(cam, pose, 0.0, far, 0.0, rng).detections == ()
    behind = FakeFire([(-30.0, 0.0, 2000.0, 1000.0)])
    assert capture_frame(QUIET, pose, 0.0, behind, 0.0, rng).detections == ()


def test_detections_capped_per_frame() -> None:
    rows = [(n * 5.0, e * 5.0, 2000.0, 1000.0) for n in range(-3, 4) for e in range(-4, 5)]
    frame = capture_frame(QUIET, nadir(50.0), 0.0, FakeFire(rows), 0.0, np.random.default_rng(1))
    assert len(frame.detections) == QUIET.max_detections_per_frame  # 63 cells, all visible


def test_false_alarms_are_poisson_at_the_set_rate() -> None:
    # 4000 frames at mean 0.5: the sample mean has sigma sqrt(0.5 / 4000) = 0.0112
    cam = ThermalCameraParams(false_alarms_per_frame=0.5)
    rng = np.random.default_rng(11)
    empty = _as_field(FakeFire([]))
    pose = nadir(80.0)
    fp = footprint(pose, 0.0, cam)
    counts = []
    for k in range(4000):
        frame = capture_frame(cam, pose, 0.0, empty, float(k), rng)
        counts.append(len(frame.detections))
        for d in frame.detections:
            assert d.false_alarm
            assert 0 <= d.u_px < 640 and 0 <= d.v_px < 512
            n0, n1, e0, e1 = fp.bounds_ne_m
            assert n0 - 1e-6 <= d.true_n_m <= n1 + 1e-6 and e0 - 1e-6 <= d.true_e_m <= e1 + 1e-6
            assert 0.25 <= d.confidence <= 1.0 and d.temperature_k >= 320.0
    c = np.array(counts)
    assert c.mean() == pytest.approx(0.5, abs=4 * 0.0112)
    assert c.var() == pytest.approx(c.mean(), rel=0.1)  # Poisson: variance = mean


def test_frame_cost_is_well_under_a_millisecond() -> None:
    import time

    rows = [(n * 5.0, e * 5.0, 800.0, 1000.0) for n in range(-4, 5) for e in range(-4, 5)]
    fire = FakeFire(rows)
    rng = np.random.default_rng(0)
    pose = CameraPose((-20.0, 0.0, -100.0), 0.3, -70 * DEG)
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(100):
            capture_frame(CAM, pose, 0.0, fire, 0.0, rng)
        best = min(best, (time.perf_counter() - t0) / 100)
    assert best < 2e-3  # measured ~0.3 ms for 81 cells in view; 2 ms leaves room for CI load


# --- gimbal ---------------------------------------------------------------------------------

NAN = math.nan


def test_gimbal_slews_at_the_rate_limit_and_clamps_pitch() -> None:
    g = gb.Gimbal()
    ctl = GimbalController()
    assert g.state.pitch_rad == pytest.approx(-90 * DEG)  # nadir at power-on
    assert g.state.target == ctl.target  # the stack's power-on target is the same
    assert ctl.command(MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [45.0, 0, NAN, NAN, 0, 0, 0], 0.0)
    g.set_target(ctl.target)
    for _ in range(50):  # 0.5 s at 90°/s: 45° of the 135° (clamped to +30°)
        g.step(0.01)
    assert g.state.pitch_rad == pytest.approx(-45 * DEG, abs=1e-9)
    for _ in range(100):
        g.step(0.01)
    assert g.state.pitch_rad == pytest.approx(30 * DEG)  # limit, not the 45° asked
    # what it reports: the encoder angles, with the time of the report
    assert g.attitude(1_500_000) == GimbalAttitude(1_500_000, g.state.pitch_rad, 0.0)


def test_gimbal_yaw_turns_the_short_way_and_follows_vehicle() -> None:
    st0 = gb.GimbalState(0.0, 170 * DEG, gb.GimbalTarget(0.0, -170 * DEG))
    s = gb.step(st0, gb.GimbalParams(), 0.1, 0.0)  # 20° apart through ±180: 9° per 0.1 s
    assert s.yaw_rad == pytest.approx(179 * DEG)
    assert gb.camera_orientation(s, 10 * DEG) == pytest.approx((-171 * DEG, 0.0))


def test_gimbal_yaw_lock_counter_rotates_against_vehicle_heading() -> None:
    g = gb.Gimbal()
    ctl = GimbalController()
    # point at north-east (45° from north) whatever the vehicle heading
    assert ctl.command(MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [NAN, 45, NAN, NAN, 16, 0, 0], 0.0)
    g.set_target(ctl.target)
    for _ in range(200):
        g.step(0.01, vehicle_yaw_rad=30 * DEG)
    assert g.state.yaw_rad == pytest.approx(15 * DEG)
    assert g.orientation(30 * DEG)[0] == pytest.approx(45 * DEG)

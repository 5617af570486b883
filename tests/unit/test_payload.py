"""The fire payload: photo triggers, gimbal commands, detection frames and fire reports.

The stack's :class:`FirePayload` runs against the simulator's camera and gimbal
(:class:`PayloadSim`) wired as the vehicle wires them: target in, attitude and frames out."""

from __future__ import annotations

import ast
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.camera import CameraFrame, GimbalAttitude, HotSpot
from autopilot.msg.estimate import Estimate
from autopilot.payload.payload import (
    CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    CMD_DO_SET_CAM_TRIGG_DIST,
    CMD_DO_SET_CAM_TRIGG_INTERVAL,
    CMD_DO_SET_ROI_LOCATION,
    CMD_DO_SET_ROI_NONE,
    CMD_IMAGE_START_CAPTURE,
    CMD_IMAGE_STOP_CAPTURE,
    FirePayload,
    FireReported,
    PhotoTaken,
)
from autopilot.sitl.payload_sim import PayloadSim

LEVEL = (1.0, 0.0, 0.0, 0.0)
NAN = float("nan")


def est_at(n: float, e: float, alt: float, t_us: int = 0) -> Estimate:
    return Estimate(t_us, (n, e, -alt), (0.0, 0.0, 0.0), LEVEL, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0),
                    (0.0, 0.0, 0.0))  # fmt: skip


class OneBurningCell:
    """A 5 m cell burning at (100, 0) from t = 0: intensity 2000 kW/m, 900 K."""

    cell_size_m = 5.0

    def burning_cells_in(
        self, n_min: float, n_max: float, e_min: float, e_max: float, t_s: float
    ) -> np.ndarray:
        if n_min <= 100.0 <= n_max and e_min <= 0.0 <= e_max:
            return np.array([[100.0, 0.0, 2000.0, 900.0]])
        return np.zeros((0, 4))


class Rig:
    """The stack's payload with the simulated devices, as the vehicle composes them."""

    def __init__(self, fire: OneBurningCell | None = None) -> None:
        self.sim = PayloadSim(fire, np.random.default_rng(0))
        self.stack = FirePayload(PX4_SITL_HOME, self.sim.camera_params.info())

    def tick(self, t_us: int, n: float, e: float, alt: float, airborne: bool = True) -> None:
        """One outer tick at estimated = true position, heading north."""
        self.sim.tick(self.stack, t_us, (n, e, -alt), 0.0, est_at(n, e, alt, t_us), airborne)


def payload(fire: OneBurningCell | None = None) -> Rig:
    return Rig(fire)


def fly(r: Rig, n: float, e: float, alt: float, seconds: float, t0_us: int = 0) -> int:
    """Outer ticks (50 Hz) at a fixed estimated = true position; returns the end time."""
    t = t0_us
    for _ in range(round(seconds * 50)):
        t += 20_000
        r.tick(t, n, e, alt)
    return t


def test_interval_capture_takes_count_photos_one_interval_apart() -> None:
    r = payload()
    p = r.stack
    # IMAGE_START_CAPTURE: param2 interval 1 s, param3 three images
    assert p.handle(CMD_IMAGE_START_CAPTURE, (0.0, 1.0, 3.0), est_at(0, 0, 20), 0)
    fly(r, 0.0, 0.0, 20.0, 5.0)
    photos = [r for r in p.drain() if isinstance(r, PhotoTaken)]
    assert [ph.index for ph in photos] == [1, 2, 3]
    # first at the first tick (20 ms), then every 1 s
    assert [ph.time_us for ph in photos] == [20_000, 1_020_000, 2_020_000]
    assert photos[0].relative_alt_m == pytest.approx(20.0)


def test_distance_trigger_fires_every_20_m_until_stopped() -> None:
    r = payload()
    p = r.stack
    assert p.handle(CMD_DO_SET_CAM_TRIGG_DIST, (20.0, 0.0, 0.0), est_at(0, 0, 20), 0)
    t = 0
    for k in range(101):  # 0..100 m north in 1 m steps
        t += 20_000
        r.tick(t, float(k), 0.0, 20.0)
    assert len([x for x in p.drain() if isinstance(x, PhotoTaken)]) == 6  # 0, 20, ..., 100 m
    assert p.handle(CMD_IMAGE_STOP_CAPTURE, (), est_at(0, 0, 20), t)
    r.tick(t + 20_000, 200.0, 0.0, 20.0)
    assert p.drain() == []
    assert not p.handle(CMD_DO_SET_CAM_TRIGG_DIST, (NAN,), est_at(0, 0, 20), t)  # refused


def test_gimbal_command_points_the_camera() -> None:
    r = payload()
    p = r.stack
    # DO_GIMBAL_MANAGER_PITCHYAW: pitch -45 deg, yaw 0; slews at 90 deg/s from nadir
    assert p.handle(
        CMD_DO_GIMBAL_MANAGER_PITCHYAW, (-45.0, 0.0, NAN, NAN, 0.0), est_at(0, 0, 20), 0
    )
    fly(r, 0.0, 0.0, 20.0, 1.0)
    assert r.sim.gimbal.state.pitch_rad == pytest.approx(np.radians(-45.0), abs=1e-6)
    # the stack knows it from the gimbal's report, sent when the angles change: 45° at
    # 1.8° per 20 ms step, steps from t = 20 ms -> the 25th and last at t = 500 ms
    assert p.gimbal.attitude.pitch_rad == r.sim.gimbal.state.pitch_rad
    assert p.gimbal.attitude.time_us == 500_000


def test_a_still_fire_below_is_reported_once_on_its_third_frame() -> None:
    r = payload(OneBurningCell())
    p = r.stack
    fly(r, 100.0, 0.0, 40.0, 12.0)  # nadir camera right above the burning cell, 2 Hz frames
    fires = [r for r in p.drain() if isinstance(r, FireReported)]
    assert p.frames == 24
    # confirmed once seen in 3 frames (0.02, 0.52, 1.02 s); a fire that does not move
    # (by more than its uncertainty) is not reported again
    assert [round(f.time_us / 1e6, 2) for f in fires] == [1.02]
    assert fires[0].new and fires[0].merged == ()
    assert math.isfinite(fires[0].uncertainty_m) and fires[0].uncertainty_m < 1.0
    tr = fires[0].track
    assert abs(tr.n_m - 100.0) < 5.0 and abs(tr.e_m) < 5.0  # a perfect estimate: in the cell
    # every stack record has its truth row on the simulator side, on the same key
    truth = {(t.time_s, t.hot_spot): t for t in r.sim.truth}
    assert p.tracker.records and all((x.time_s, x.hot_spot) in truth for x in p.tracker.records)
    assert {(t.true_n_m, t.true_e_m) for t in r.sim.truth if not t.false_alarm} == {(100.0, 0.0)}


class OneMovingCell(OneBurningCell):
    """The burning cell running north at 1 m/s from (100, 0) at t = 0."""

    def burning_cells_in(
        self, n_min: float, n_max: float, e_min: float, e_max: float, t_s: float
    ) -> np.ndarray:
        n = 100.0 + t_s
        if n_min <= n <= n_max and e_min <= 0.0 <= e_max:
            return np.array([[n, 0.0, 2000.0, 900.0]])
        return np.zeros((0, 4))


def test_a_moving_fire_is_reported_again_when_it_moved_more_than_its_uncertainty() -> None:
    r = payload(OneMovingCell())
    p = r.stack
    fly(r, 110.0, 0.0, 40.0, 20.0)  # the cell stays in the 25 m long footprint for 20 s
    fires = [x for x in p.drain() if isinstance(x, FireReported)]
    assert fires[0].new and all(not f.new for f in fires[1:])
    assert len({f.track.track_id for f in fires}) == 1
    # updates at most every 5 s, each after a move larger than the uncertainty it carries
    times = [f.time_us / 1e6 for f in fires]
    assert len(times) >= 3 and round(times[0], 2) == 1.02
    assert all(b - a >= 5.0 for a, b in itertools.pairwise(times))
    for a, b in itertools.pairwise(fires):
        moved = math.hypot(
            b.track.recent_n_m - a.track.recent_n_m, b.track.recent_e_m - a.track.recent_e_m
        )
        assert moved > b.uncertainty_m > 0.0
    assert fires[-1].track.recent_n_m > fires[0].track.recent_n_m + 8.0  # the row moves north


def test_no_detection_frames_below_10_m_or_on_the_ground() -> None:
    r = payload(OneBurningCell())
    p = r.stack
    fly(r, 100.0, 0.0, 8.0, 5.0)
    assert p.frames == 0
    r.tick(10**7, 100.0, 0.0, 40.0, airborne=False)
    assert p.frames == 0 and p.drain() == [] and r.sim.truth == []


def test_the_stack_geolocates_with_the_mapped_ground_under_its_estimate() -> None:
    # map: ground 15 m up everywhere; estimate 55 m above home = 40 m above the ground.
    # A hot spot 40 px right of centre (u = 360) on a nadir frame: ground offset east =
    # 40 px * 40 m / fx 772.55 px = 2.0711 m
    p = FirePayload(PX4_SITL_HOME, terrain=lambda n, e: 15.0)
    est = est_at(100.0, 0.0, 55.0, 1_000_000)
    assert p.update(1_000_000, est, True)  # 40 m above the map: a frame is due
    frame = CameraFrame(
        1_000_000, GimbalAttitude(980_000, np.radians(-90.0), 0.0), (HotSpot(360, 256, 700, 0.9),)
    )
    p.on_frame(frame, est)
    (rec,) = p.tracker.records
    assert (rec.reported_n_m, rec.reported_e_m) == pytest.approx((100.0, 2.0711), abs=1e-4)
    assert rec.reported_alt_m == pytest.approx(488.0 + 15.0)
    # 9 m above the mapped ground: below MIN_DETECTION_HEIGHT_M, no frame is triggered
    assert not p.update(3_000_000, est_at(100.0, 0.0, 24.0, 3_000_000), True)


def test_the_stack_side_of_the_payload_imports_nothing_from_sim() -> None:
    # the boundary: payload, its messages and the camera component know the world only
    # through CameraFrame / GimbalAttitude and the CameraInfo handed at start
    root = Path(__file__).resolve().parents[2]
    files = [
        *sorted((root / "autopilot" / "payload").glob("*.py")),
        root / "autopilot" / "msg" / "camera.py",
        root / "autopilot" / "mavlink" / "camera_component.py",
    ]
    assert len(files) >= 8
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not [n for n in names if n == "sim" or n.startswith("sim.")], path


def test_roi_points_the_gimbal_at_the_location_and_roi_none_stops() -> None:
    r = payload()
    p = r.stack
    # DO_SET_ROI_LOCATION as COMMAND_LONG (degrees): 40 m north of home on the ground,
    # the vehicle 40 m up over home -> pitch -45°, yaw 0 (north), locked to north
    lat, lon, _ = PX4_SITL_HOME.to_geodetic(40.0, 0.0, 0.0)
    assert p.handle(CMD_DO_SET_ROI_LOCATION, (0, 0, 0, 0, lat, lon, 0.0), est_at(0, 0, 40), 0)
    fly(r, 0.0, 0.0, 40.0, 1.0)  # 45° at 90°/s: settled after 0.5 s
    assert r.sim.gimbal.state.pitch_rad == pytest.approx(np.radians(-45.0), abs=1e-6)
    assert p.gimbal.attitude.pitch_rad == pytest.approx(np.radians(-45.0), abs=1e-6)
    # 80 m north (40 m past it): re-aimed within 0.2 s, it looks back south; the yaw axis
    # turns 180° at 90°/s in 2 s, so after 3 s it is there (±180°: the same direction)
    t = fly(r, 80.0, 0.0, 40.0, 3.0, t0_us=1_000_000)
    assert p.gimbal.target.yaw_rad == pytest.approx(np.pi)
    yaw = r.sim.gimbal.state.yaw_rad  # relative to the heading (north)
    assert abs(math.remainder(yaw - np.pi, 2 * np.pi)) < 1e-6
    # ROI none: the gimbal stays where it points; a mission item (degE7) sets it again
    assert p.handle(CMD_DO_SET_ROI_NONE, (), est_at(80, 0, 40), t)
    assert p.gimbal.roi_ned_m is None
    ok = p.handle(
        CMD_DO_SET_ROI_LOCATION, (0, 0, 0, 0, lat * 1e7, lon * 1e7, 0.0), est_at(80, 0, 40),
        t, xy_deg_e7=True,
    )  # fmt: skip
    assert ok and p.gimbal.roi_ned_m == pytest.approx((40.0, 0.0, 0.0), abs=1e-6)
    # no position: refused
    assert not p.handle(CMD_DO_SET_ROI_LOCATION, (0, 0, 0, 0, NAN, NAN, 0.0), est_at(0, 0, 9), t)
    assert not p.handle(CMD_DO_SET_ROI_LOCATION, (0,) * 7, est_at(0, 0, 9), t)


@pytest.mark.parametrize(
    ("command", "params"),
    [
        (CMD_IMAGE_START_CAPTURE, (0.0, math.inf, 1.0)),
        (CMD_IMAGE_START_CAPTURE, (0.0, 1.0, math.inf)),
        (CMD_IMAGE_START_CAPTURE, (0.0, 1.0, 1e30)),
        (CMD_DO_SET_CAM_TRIGG_DIST, (math.inf, 0.0, 0.0)),
        (CMD_DO_SET_CAM_TRIGG_INTERVAL, (math.inf, 0.0, 0.0)),
    ],
)
def test_unschedulable_capture_parameters_are_refused_and_change_nothing(
    command: int, params: tuple[float, ...]
) -> None:
    # found by the peer-input fuzz test: an infinite interval raised OverflowError at the
    # next payload update (round(inf * 1e6)); now the command is refused
    r = payload()
    p = r.stack
    assert not p.handle(command, params, est_at(0, 0, 20), 0)
    fly(r, 0.0, 0.0, 20.0, 2.0)
    assert [x for x in p.drain() if isinstance(x, PhotoTaken)] == []
    assert p.photo_interval_s == 0.0

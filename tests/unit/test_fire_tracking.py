"""AUTO.FOLLOW_TARGET: the fire-front estimator, the follow geometry, the mode, and the Show.

The Show (issue 5): in the default fire scenario (ignition at (200, -300) N/E, head
0.5 m/s toward 060 deg) the vehicle takes off, flies toward the fire with the camera
pitched forward, switches to Follow Target (DO_SET_MODE custom 4 / 8) once the fire is in
view, and follows the front it detects for 5 minutes of spread. Its TRUE horizontal
distance to the TRUE fire line (the boundary of FireModel.perimeter(t)) is sampled every
second and must stay within FLW_TGT_DST +- 10 m. Figures measured with seed 0 are in
docs/fire_tracking.md; ``python -m tests.unit.test_fire_tracking`` redraws
docs/images/fire_tracking.png.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2
from shapely.geometry import Point

from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import ACCEPTED, TEMPORARILY_REJECTED
from autopilot.payload.fire_detection import DetectionRecord
from autopilot.payload.fire_tracking import (
    FollowConfig,
    FollowTargetTask,
    FrontParams,
    GcsTarget,
    estimate_front,
    front_speed_m_s,
    gimbal_aim,
    target_from_follow_target,
)
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.detection_truth import join_truth
from sim.fire import FireModel
from sim.world import load_scenario

try:
    from tests.unit.test_commander_sim import Sim, command, estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import Sim, command, estimate_at  # type: ignore[no-redef]

NAN = math.nan
ROOT = Path(__file__).resolve().parents[2]
FIRE_SURVEY = ROOT / "sim" / "scenarios" / "fire_survey.toml"
ARM, TAKEOFF, SET_MODE, REPOSITION, GIMBAL_PITCHYAW = 400, 22, 176, 192, 1000
STAND_OFF_M = 30.0  # FLW_TGT_DST default
TOLERANCE_M = 10.0
TRACK_S = 300  # 5 minutes of spread
SETTLE_S = 20  # from the mode switch to the start of the 5 minutes (the approach)


# ---- front estimator on synthetic detections ----------------------------------------------


def block(now_s: float, age_s: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A burning patch: detections on a 4 m grid, n in -8..8, e in -8..0, all ``age_s`` old."""
    n, e = np.meshgrid([-8.0, -4.0, 0.0, 4.0, 8.0], [-8.0, -4.0, 0.0], indexing="ij")
    t = np.full(n.size, now_s - age_s)
    return t, n.ravel(), e.ravel()


def test_front_point_is_the_nearest_edge_and_the_normal_points_out_of_the_fire() -> None:
    t, n, e = block(100.0)
    front = estimate_front(t, n, e, (0.0, 50.0), 100.0)
    assert front is not None
    # the 5 nearest to (0, 50) are the e = 0 row (50, 50.16, 50.16, 50.64, 50.64 m; the next,
    # (0, -4), is 54 m): their mean is (0, 0). Centroid of the 15: (0, -4). Normal (0, 4)/4.
    assert front.point_ne_m == pytest.approx((0.0, 0.0), abs=1e-9)
    assert front.centroid_ne_m == pytest.approx((0.0, -4.0), abs=1e-9)
    assert front.normal_ne == pytest.approx((0.0, 1.0), abs=1e-9)
    assert (front.n_recent, front.n_window, front.time_s) == (15, 15, 99.0)


def test_seen_from_the_other_side_the_front_is_the_other_edge() -> None:
    t, n, e = block(100.0)
    front = estimate_front(t, n, e, (0.0, -50.0), 100.0)
    assert front is not None
    # nearest row e = -8 -> (0, -8); (0, -8) - (0, -4) = (0, -4) -> normal (0, -1)
    assert front.point_ne_m == pytest.approx((0.0, -8.0), abs=1e-9)
    assert front.normal_ne == pytest.approx((0.0, -1.0), abs=1e-9)


def test_an_isolated_false_alarm_nearer_the_vehicle_is_ignored() -> None:
    t, n, e = block(100.0)
    # a lone hot spot at (0, 30): 20 m nearer than the fire, no neighbour within 10 m
    t, n, e = np.append(t, 99.5), np.append(n, 0.0), np.append(e, 30.0)
    front = estimate_front(t, n, e, (0.0, 50.0), 100.0)
    assert front is not None and front.point_ne_m == pytest.approx((0.0, 0.0), abs=1e-9)
    assert front.n_window == 15


def test_old_detections_leave_the_window_and_stale_ones_mean_no_front() -> None:
    t, n, e = block(100.0)
    # a patch 40 m behind seen 100 s ago: outside the 45 s window, the centroid stays (0, -4)
    to, no, eo = block(0.0)
    front = estimate_front(
        np.concatenate((t, to)), np.concatenate((n, no)), np.concatenate((e, eo - 40.0)),
        (0.0, 50.0), 100.0,
    )  # fmt: skip
    assert front is not None and front.centroid_ne_m == pytest.approx((0.0, -4.0), abs=1e-9)
    # everything 10 s old: inside the window but none within recent_s = 6 s -> nothing to follow
    t10, n10, e10 = block(100.0, age_s=10.0)
    assert estimate_front(t10, n10, e10, (0.0, 50.0), 100.0) is None
    assert estimate_front(t10, n10, e10, (0.0, 50.0), 100.0, FrontParams(recent_s=12.0))


def test_front_speed_counts_only_motion_along_the_normal() -> None:
    # the point moves 0.5 m/s along the normal (0, 1) and 2 m/s along the front (north)
    hist = [(float(k), (2.0 * k, 0.5 * k)) for k in range(10)]
    assert front_speed_m_s(hist, (0.0, 1.0)) == pytest.approx(0.5)
    # a front seen going backwards is not followed backwards
    back = [(float(k), (0.0, -0.5 * k)) for k in range(10)]
    assert front_speed_m_s(back, (0.0, 1.0)) == 0.0


def test_gimbal_aims_down_at_the_front_point() -> None:
    pitch, yaw = gimbal_aim((0.0, 0.0, -30.0), (30.0, 30.0), 0.0)
    # d = 30 sqrt 2 = 42.43 m, h = 30 m: pitch = -atan(30 / 42.43) = -35.26 deg, yaw 45 deg
    assert math.degrees(pitch) == pytest.approx(-35.264, abs=1e-3)
    assert math.degrees(yaw) == pytest.approx(45.0)


# ---- the task, pure --------------------------------------------------------------------------


def records_of(t: np.ndarray, n: np.ndarray, e: np.ndarray) -> list[DetectionRecord]:
    return [
        DetectionRecord(float(ti), 0, float(ni), float(ei), NAN, NAN, NAN, 0.9, 700.0, 1)
        for ti, ni, ei in zip(t, n, e, strict=True)
    ]  # fmt: skip


def test_task_stands_off_on_the_unburned_side_and_points_the_camera() -> None:
    est = estimate_at((0.0, 50.0, -30.0), time_us=100_000_000)
    task = FollowTargetTask(FollowConfig(), est, PX4_SITL_HOME)
    out = task.step(est, 100_000_000, 0.02, (0.0, 0.0, 0.0), None, 0, records_of(*block(100.0)))
    # front (0, 0), normal (0, 1): 30 m out -> (0, 30), 30 m up; facing the front (-90 deg)
    assert out.setpoint.pos_ned_m == pytest.approx((0.0, 30.0, -30.0), abs=1e-9)
    assert math.degrees(out.setpoint.yaw_rad) == pytest.approx(-90.0)
    assert out.aim is not None  # pitch -atan(30 / 50) = -30.96 deg, yaw -90 deg
    assert [math.degrees(a) for a in out.aim] == pytest.approx([-30.964, -90.0], abs=1e-3)
    assert out.texts == ("Follow target: fire front 50 m away, following",)
    assert task.source == "fire"


def test_task_without_detections_holds_and_says_so_once() -> None:
    est = estimate_at((5.0, 6.0, -30.0), time_us=10_000_000)
    task = FollowTargetTask(FollowConfig(), est, PX4_SITL_HOME)
    first = task.step(est, 10_000_000, 0.02, (0.0, 0.0, 0.0), None, 0, [])
    again = task.step(est, 11_000_000, 0.02, (0.0, 0.0, 0.0), None, 0, [])
    assert first.setpoint.pos_ned_m == (5.0, 6.0, -30.0)
    assert first.texts == ("Follow target: no fire front detected, holding",)
    assert again.texts == () and task.source == "none"


def test_ground_station_target_is_followed_behind_at_the_distance() -> None:
    est = estimate_at((0.0, 0.0, -30.0))
    task = FollowTargetTask(FollowConfig(), est, PX4_SITL_HOME)
    still = GcsTarget(0, (100.0, 0.0, NAN), (0.0, 0.0, 0.0))
    out = task.step(est, 0, 0.02, (0.0, 0.0, 0.0), still, 0, [])
    # a standing target keeps the vehicle's side: course = bearing 0, FA 180 -> 30 m south
    assert out.setpoint.pos_ned_m == pytest.approx((70.0, 0.0, -30.0))
    assert task.source == "gcs"
    # no FOLLOW_TARGET for 2.5 s (> 2 s): the target is dropped
    late = task.step(est, 2_500_000, 0.02, (0.0, 0.0, 0.0), still, 2_500_000, [])
    assert "Follow target: ground station target lost" in late.texts


def test_follow_target_message_is_decoded_into_ned() -> None:
    lat, lon, alt = PX4_SITL_HOME.to_geodetic(100.0, 50.0, -20.0)
    msg = mavlink2.MAVLink_follow_target_message(
        0, 1 | 2, round(lat * 1e7), round(lon * 1e7), alt, [1.0, 2.0, 0.0], [NAN] * 3,
        [1.0, NAN, NAN, NAN], [NAN] * 3, [NAN] * 3, 0,
    )  # fmt: skip
    tgt = target_from_follow_target(msg, PX4_SITL_HOME, 7)
    assert tgt is not None and tgt.received_us == 7
    assert tgt.pos_ned_m == pytest.approx((100.0, 50.0, -20.0), abs=0.02)  # 1e-7 deg = 1.1 cm
    assert tgt.vel_ned_m_s == (1.0, 2.0, 0.0)
    no_pos = mavlink2.MAVLink_follow_target_message(
        0, 0, 1, 1, alt, [0.0] * 3, [0.0] * 3, [1.0, 0, 0, 0], [0.0] * 3, [0.0] * 3, 0
    )
    assert target_from_follow_target(no_pos, PX4_SITL_HOME, 7) is None


# ---- the mode in the commander -------------------------------------------------------------


def test_follow_target_mode_needs_a_flying_vehicle_and_a_global_position() -> None:
    sim = Sim()
    assert sim.do(command(SET_MODE, 1, 4, 8)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Follow Target mode denied: vehicle not flying"
    sim.do(command(ARM, 1))
    sim.do(command(TAKEOFF))
    sim.run(20.0)
    sim.flags["global_position_valid"] = False
    assert sim.do(command(SET_MODE, 1, 4, 8)) == TEMPORARILY_REJECTED
    assert sim.texts[-1] == "Follow Target mode denied: no global position"
    sim.flags["global_position_valid"] = True
    assert sim.do(command(SET_MODE, 1, 4, 8)) == ACCEPTED
    assert sim.cmdr.mode is FlightMode.FOLLOW_TARGET
    assert sim.cmdr.custom_mode == 4 << 16 | 8 << 24


def test_commander_follows_follow_target_messages_from_a_walking_target() -> None:
    sim = Sim()
    sim.do(command(ARM, 1))
    sim.do(command(TAKEOFF))
    sim.run(20.0)
    assert sim.do(command(SET_MODE, 1, 4, 8)) == ACCEPTED
    for k in range(60):  # the target walks east at 2 m/s from (50, 0); 1 Hz as MAVSDK sends
        lat, lon, alt = PX4_SITL_HOME.to_geodetic(50.0, 2.0 * k, 0.0)
        sim.send(mavlink2.MAVLink_follow_target_message(
            k * 1000, 3, round(lat * 1e7), round(lon * 1e7), alt, [0.0, 2.0, 0.0], [NAN] * 3,
            [1.0, NAN, NAN, NAN], [NAN] * 3, [NAN] * 3, 0,
        ))  # fmt: skip
        sim.run(1.0)
    # after 60 s the target is at (50, 120) heading east: 30 m behind is (50, 90), 30 m up
    n, e, d = sim.vehicle.pos
    assert math.hypot(n - 50.0, e - 90.0) < 3.0 and d == pytest.approx(-30.0, abs=1.0)
    assert "Follow target: following the ground station's target" in sim.texts


# ---- the Show: the real vehicle over the default fire ---------------------------------------


@dataclass
class TrackingRun:
    switch_s: float
    time_s: np.ndarray
    true_ne_m: np.ndarray
    """(k, 2) true vehicle positions, one per second from the switch."""
    front_dist_m: np.ndarray
    """True horizontal distance to the true fire line (negative: over the burned area)."""
    fire: FireModel
    texts: list[str]
    final_mode: FlightMode
    final_source: str

    @property
    def measured(self) -> np.ndarray:
        """The 5 minutes of the issue: from SETTLE_S after the switch."""
        return self.front_dist_m[SETTLE_S : SETTLE_S + TRACK_S + 1]


def _cmd(v: Vehicle, cmd: int, *params: float) -> int:
    p7 = (tuple(params) + (NAN,) * 7)[:7]
    req = CommandRequest(cmd, p7, False, 0, 255, 190, 0)  # type: ignore[arg-type]
    if cmd == GIMBAL_PITCHYAW:
        return 0 if v.payload.handle(cmd, p7, v.estimate, v.now_us) else 4
    return v.commander.handle_command(req, v.estimate, v.now_us).result


def fly_fire_tracking(seed: int = 0) -> TrackingRun:
    v = Vehicle(VehicleConfig(links=1, seed=seed, scenario=load_scenario(FIRE_SURVEY)))
    texts: list[str] = []
    v.text_listeners.append(lambda _severity, text: texts.append(text))  # every STATUSTEXT
    while v.commander.arming_refusal(v.estimate, v.now_us) is not None:
        v.run_for(0.5)
    assert _cmd(v, ARM, 1.0) == ACCEPTED
    assert _cmd(v, TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, v.config.home.alt_m + 30.0) == 0
    v.run_for(15.0)
    # toward the fire, stopping east of the GPS-degraded strip (e < -220), facing the
    # ignition with the camera 35 deg down: the fire comes into view on the way
    wp_n, wp_e = 250.0, -205.0
    yaw_deg = math.degrees(math.atan2(-300.0 - wp_e, 200.0 - wp_n))
    lat, lon, alt = v.config.home.to_geodetic(wp_n, wp_e, -30.0)
    assert _cmd(v, REPOSITION, 10.0, 1, 0, yaw_deg, lat, lon, alt) == ACCEPTED
    assert _cmd(v, GIMBAL_PITCHYAW, -35.0, yaw_deg, NAN, NAN, 64.0) == 0
    fire = v.payload_sim.fire
    assert isinstance(fire, FireModel)

    def fire_in_view() -> bool:  # the harness's truth: a real (not false-alarm) detection
        recs = join_truth(v.payload.tracker.records[-64:], v.payload_sim.truth)
        return any(not r.false_alarm and r.time_s > v.now_us * 1e-6 - 2.0 for r in recs)

    while not (fire_in_view() and v.commander.mode is FlightMode.LOITER):
        v.run_for(1.0)
        assert v.now_us < 200e6, "the fire never came into view"
    assert _cmd(v, SET_MODE, 1.0, 4.0, 8.0) == ACCEPTED  # custom, AUTO, FOLLOW_TARGET
    switch_s = v.now_us * 1e-6
    times, ne, dist = [], [], []
    for _ in range(SETTLE_S + TRACK_S + 1):
        t = v.now_us * 1e-6
        n, e, _d = v.plant.pos_ned_m
        per = fire.perimeter(t)
        p = Point(n, e)
        d = per.boundary.distance(p)
        times.append(t)
        ne.append((n, e))
        dist.append(-d if per.contains(p) else d)
        v.run_for(1.0)
    task = v.commander.follow_task
    return TrackingRun(
        switch_s, np.array(times), np.array(ne), np.array(dist), fire, texts,
        v.commander.mode, task.source if task is not None else "",
    )  # fmt: skip


@pytest.fixture(scope="module")
def run() -> TrackingRun:
    return fly_fire_tracking()


def test_show_distance_to_the_true_front_stays_within_the_stand_off_band(run: TrackingRun) -> None:
    d = run.measured
    assert len(d) == TRACK_S + 1
    assert run.final_mode is FlightMode.FOLLOW_TARGET and run.final_source == "fire"
    assert d.min() >= STAND_OFF_M - TOLERANCE_M and d.max() <= STAND_OFF_M + TOLERANCE_M, (
        f"min {d.min():.1f} max {d.max():.1f} m"
    )


def test_show_the_vehicle_moves_with_the_head_of_the_fire(run: TrackingRun) -> None:
    # 5 min at the head's 0.5 m/s: the front, and the vehicle with it, moves ~150 m
    a = run.true_ne_m[SETTLE_S]
    b = run.true_ne_m[SETTLE_S + TRACK_S]
    moved = math.hypot(b[0] - a[0], b[1] - a[1])
    assert 110.0 < moved < 190.0
    bearing = math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))
    assert 30.0 < bearing < 90.0  # downwind, as the head (060 deg)
    assert any(t.startswith("Follow target: fire front") for t in run.texts)


def test_show_picture_is_a_png(run: TrackingRun, tmp_path: Path) -> None:
    out = plot_tracking(run, tmp_path / "fire_tracking.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def plot_tracking(run: TrackingRun, path: Path) -> Path:
    """Track over the fire perimeters every minute, and the distance to the front in time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.1, 1]})
    t0 = run.time_s[SETTLE_S]
    cmap = plt.get_cmap("autumn")
    for k, minute in enumerate(range(0, 6)):
        t = t0 + 60.0 * minute
        per = run.fire.perimeter(t)
        for poly in per.geoms:
            n, e = poly.exterior.xy
            ax.plot(e, n, color=cmap(k / 6), lw=1.2, label=f"fire line t = {t:.0f} s")
        i = SETTLE_S + 60 * minute
        ax.plot(*run.true_ne_m[i, ::-1], "o", color=cmap(k / 6), mec="k", ms=6)
    ax.plot(run.true_ne_m[:, 1], run.true_ne_m[:, 0], "b-", lw=1.2, label="vehicle (truth)")
    ax.plot(-300.0, 200.0, "k*", ms=10, label="ignition")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_title("Follow Target on the fire front (dots: vehicle at each line's time)")
    ax.legend(fontsize=7, loc="lower right")
    rel = run.time_s - run.switch_s
    bx.axhspan(STAND_OFF_M - TOLERANCE_M, STAND_OFF_M + TOLERANCE_M, color="g", alpha=0.12,
               label="FLW_TGT_DST +- 10 m")  # fmt: skip
    bx.axhline(STAND_OFF_M, color="g", lw=0.8)
    bx.axvspan(0, SETTLE_S, color="0.85", label="approach")
    bx.plot(rel, run.front_dist_m, "b-", label="true distance to the true fire line")
    d = run.measured
    rms = math.sqrt(float(np.mean((d - STAND_OFF_M) ** 2)))
    bx.set_title(f"5 min: min {d.min():.1f} m, max {d.max():.1f} m, RMS error {rms:.1f} m")
    bx.set_xlabel("time since switching to Follow Target (s)")
    bx.set_ylabel("distance (m)")
    bx.set_ylim(0.0, 60.0)
    bx.grid(alpha=0.3)
    bx.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    r = fly_fire_tracking()
    m = r.measured
    rms = math.sqrt(float(np.mean((m - STAND_OFF_M) ** 2)))
    print(f"switch at {r.switch_s:.1f} s; 5 min: min {m.min():.2f} max {m.max():.2f} "
          f"mean {m.mean():.2f} RMS error {rms:.2f} m")  # fmt: skip
    print(plot_tracking(r, ROOT / "docs" / "images" / "fire_tracking.png"))

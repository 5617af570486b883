"""The vehicle flies on its EKF, fed by the scenario's GNSS receiver (in-process Vehicle).

Hover holds position on the estimate; a 20 m glitch in the receiver's output does not move
the estimate; the SYS_STATUS GPS bit (and so MAVSDK's is_global_position_ok) follows the
receiver's fix and the estimate's validity; SYS_EST_TRUTH = 1 flies on ground truth; the
scenario's wind reaches the plant and WIND_COV's drag-based estimate finds it.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.msg.sensors import GnssFix
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.gnss_receiver import GnssReceiver
from sim.plant import PlantState
from sim.world import DegradedArea, Wind, default_scenario

HOVER_ALT_M = 10.0


def hover_plan(path: Path, alt_m: float = HOVER_ALT_M) -> Path:
    """A one-item QGC plan: take off at home; after the last item the vehicle holds there."""
    home = default_scenario().home
    item = {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": 22,
        "doJumpId": 1,
        "frame": 3,
        "params": [0, 0, 0, None, home.lat_deg, home.lon_deg, alt_m],
    }
    plan = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "test",
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 5,
                    "hoverSpeed": 5, "items": [item],
                    "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m]},
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
    }  # fmt: skip
    path.write_text(json.dumps(plan))
    return path


def hovering(tmp_path: Path, config: VehicleConfig | None = None) -> Vehicle:
    v = Vehicle(config or VehicleConfig(auto_start=True, links=1))
    v.preload_plan(hover_plan(tmp_path / "hover.plan"))
    v.run_for(25.0)  # align, arm, climb at ~1 m/s... settle
    assert v.commander.armed and abs(v.truth_altitude_m() - HOVER_ALT_M) < 2.0
    return v


def horizontal(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def gps_bits(v: Vehicle) -> tuple[bool, bool]:
    """(SYS_STATUS GPS healthy bit, MAVSDK's is_global_position_ok). MAVSDK's telemetry
    plugin sets global (and local) position ok when MAV_SYS_STATUS_SENSOR_GPS is present,
    enabled and healthy in SYS_STATUS."""
    msg = v.telemetry.sys_status(v.now_us)
    g = mav.MAV_SYS_STATUS_SENSOR_GPS
    healthy = bool(msg.onboard_control_sensors_health & g)
    mavsdk_ok = bool(
        msg.onboard_control_sensors_present
        & msg.onboard_control_sensors_enabled
        & msg.onboard_control_sensors_health
        & g
    )
    return healthy, mavsdk_ok


def test_hover_on_the_ekf_holds_position(tmp_path: Path) -> None:
    v = hovering(tmp_path)
    assert v.estimator is v.nav  # SYS_EST_TRUTH 0: no truth override
    worst_truth = worst_err = 0.0
    differs = False
    for _ in range(20 * 50):  # 20 s, checked at the outer rate
        for _ in range(5):
            v.tick()
        est = v.estimator.current()
        assert est.local_position_valid and est.global_position_valid
        worst_truth = max(worst_truth, horizontal(v.plant.pos_ned_m, (0.0, 0.0)))
        worst_err = max(worst_err, horizontal(v.plant.pos_ned_m, est.pos_ned_m))
        differs = differs or est.pos_ned_m != v.plant.pos_ned_m
    print(f"hover: truth within {worst_truth:.2f} m of home, estimate error <= {worst_err:.2f} m")
    assert differs  # it is an estimate, not the truth
    # the receiver's open-sky error is ~0.7 m RMS horizontally (30 s correlated); the hold
    # follows the estimate, and home was taken from the estimate at arming, so the truth
    # stays within the error then plus the error now (2 x ~0.7 m) plus a few cm of control
    assert worst_err < 1.5
    assert worst_truth < 2.0


class GlitchingReceiver:
    """Wraps the receiver: fixes measured in [t0, t1) are moved ``offset_n_m`` north."""

    def __init__(self, inner: GnssReceiver, t0_us: int, t1_us: int, offset_n_m: float) -> None:
        self.inner = inner
        self.t0_us, self.t1_us, self.offset_n_m = t0_us, t1_us, offset_n_m
        self.tracked = inner.tracked

    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None:
        fix = self.inner.gnss(s, time_us)
        self.tracked = self.inner.tracked
        if fix is None or not self.t0_us <= fix.time_us < self.t1_us:
            return fix
        origin = self.inner.world.origin
        n, e, d = origin.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
        lat, lon, alt = origin.to_geodetic(n + self.offset_n_m, e, d)
        return replace(fix, lat_deg=lat, lon_deg=lon, alt_amsl_m=alt)


def test_a_20_m_gnss_glitch_does_not_move_the_estimate(tmp_path: Path) -> None:
    v = hovering(tmp_path)
    t0 = v.now_us + 1_000_000
    rx = v.gnss_receiver
    assert isinstance(rx, GnssReceiver)  # healthy: no failure wrapper yet
    v.gnss_receiver = GlitchingReceiver(rx, t0, t0 + 5_000_000, 20.0)
    worst = 0.0
    healthy_during: list[bool] = []
    for k in range(8 * 50):  # 1 s before, 5 s of glitch, 2 s after
        for _ in range(5):
            v.tick()
        est = v.estimator.current()
        worst = max(worst, horizontal(v.plant.pos_ned_m, est.pos_ned_m))
        if 100 <= k < 300:  # well inside the glitch (fixes arrive 0.1 s late)
            healthy_during.append(est.gps_healthy)
            assert est.local_position_valid  # it keeps flying on the IMU and velocity
    print(f"estimate error during and after a 20 m glitch <= {worst:.2f} m")
    assert worst < 2.0  # the figure
    assert not any(healthy_during)  # refused fixes: GNSS flagged unhealthy
    assert v.estimator.ekf.status().gnss_pos_rejections >= 40  # ~50 fixes of 5 s at 10 Hz


def test_gps_bit_drops_when_the_receiver_loses_its_fix(tmp_path: Path) -> None:
    # an outage area (a tunnel) 500..600 m north; the vehicle starts in the open at home
    outage = DegradedArea("tunnel", ((500.0, -50.0), (500.0, 50.0), (600.0, 50.0), (600.0, -50.0)),
                          outage=True)  # fmt: skip
    sc = default_scenario()
    sc = replace(sc, degraded_areas=(*sc.degraded_areas, outage))
    v = Vehicle(VehicleConfig(links=1, scenario=sc))
    v.run_for(5.0)
    assert v.gnss is not None and v.gnss.fix_type == 3
    assert gps_bits(v) == (True, True)
    # placed in the tunnel (on the ground, disarmed): the receiver has no satellites
    v.plant = replace(v.plant, pos_ned_m=(550.0, 0.0, v.plant.pos_ned_m[2]))
    v.run_for(2.0)
    assert v.gnss.fix_type == 0 and v.gnss.satellites == 0
    raw = v.telemetry.gps_raw_int(v.now_us)
    assert raw is not None
    assert raw.fix_type == mav.GPS_FIX_TYPE_NO_FIX and raw.satellites_visible == 0
    assert gps_bits(v) == (False, False)
    # without aiding for EKF2_NOAID_TOUT (5 s) the local position is invalid too
    v.run_for(4.0)
    est = v.estimator.current()
    assert not est.local_position_valid and not est.global_position_valid
    # back in the open: fix, estimate valid again (after a reset to the receiver), bit set
    v.plant = replace(v.plant, pos_ned_m=(0.0, 0.0, v.plant.pos_ned_m[2]))
    v.run_for(3.0)
    assert gps_bits(v) == (True, True)


def test_truth_mode_flies_on_ground_truth(tmp_path: Path) -> None:
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.params.set("SYS_EST_TRUTH", 1)
    v.preload_plan(hover_plan(tmp_path / "hover.plan"))
    v.run_for(25.0)
    assert v.commander.armed
    for _ in range(250):
        v.tick()
        est = v.estimator.current()
        assert est.pos_ned_m == v.plant.pos_ned_m
        assert est.vel_ned_m_s == v.plant.vel_ned_m_s
        assert est.quat_wxyz == v.plant.quat_wxyz
    # flying on truth, the hold is a few centimetres (no GNSS error to follow)
    assert horizontal(v.plant.pos_ned_m, (0.0, 0.0)) < 0.2
    # and back to the EKF, which kept running: the next tick's estimate is the EKF's
    v.params.set("SYS_EST_TRUTH", 0)
    v.tick()
    est = v.estimator.current()
    assert est.pos_ned_m != v.plant.pos_ned_m
    assert horizontal(est.pos_ned_m, v.plant.pos_ned_m) < 1.5


def test_scenario_seed_and_run_seed_both_change_the_run() -> None:
    sc = default_scenario()
    a = VehicleConfig(seed=3, scenario=sc).seed_sequence.generate_state(2).tolist()
    b = VehicleConfig(seed=3, scenario=replace(sc, seed=sc.seed + 1)).seed_sequence
    c = VehicleConfig(seed=4, scenario=sc).seed_sequence
    assert a == VehicleConfig(seed=3, scenario=sc).seed_sequence.generate_state(2).tolist()
    assert a != b.generate_state(2).tolist() and a != c.generate_state(2).tolist()


@pytest.mark.parametrize("from_deg", [270.0])
def test_scenario_wind_reaches_the_plant_and_wind_cov_estimates_it(
    tmp_path: Path, from_deg: float
) -> None:
    # 5 m/s from the west (270 deg): the air moves east, (0, +5, 0) m/s
    sc = replace(default_scenario(), wind=Wind(speed_m_s=5.0, from_deg=from_deg))
    v = hovering(tmp_path, VehicleConfig(auto_start=True, links=1, scenario=sc))
    assert v.wind_ned_m_s == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)
    v.run_for(10.0)
    assert horizontal(v.plant.pos_ned_m, (0.0, 0.0)) < 1.5  # holds against the wind
    msg = v.telemetry.wind_cov(v.now_us)
    print(f"WIND_COV {msg.wind_x:.2f} {msg.wind_y:.2f} +- {msg.horiz_accuracy:.2f} m/s")
    # drag-based: accel bias (~0.05 m/s^2) over aT/m (1.0 / 2.02 = 0.5 /s) ~ 0.1 m/s
    assert msg.wind_x == pytest.approx(0.0, abs=0.5)
    assert msg.wind_y == pytest.approx(5.0, abs=0.5)
    assert math.isnan(msg.wind_z) and 0.0 < msg.horiz_accuracy < 1.0


def test_wind_cov_is_unknown_on_the_ground() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.run_for(2.0)
    msg = v.telemetry.wind_cov(v.now_us)
    assert math.isnan(msg.wind_x) and math.isnan(msg.wind_y)

"""The estimate holds at rest without aiding and survives a kill (issue 10, part 2).

In-process vehicles (as tests/unit/test_failure_injection.py): GNSS switched off with
MAV_CMD_INJECT_FAILURE while the vehicle stands on the ground for 10 minutes; a forced
disarm (MAV_CMD_COMPONENT_ARM_DISARM, param2 21196) at 15 m. The truth is read here only, to
score the estimate. Before this change the first drifted to 3 km in 5 minutes and the
second reported -88 m at 12.6 m/s for ~8 s on the ground, accepting a re-arm there.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from autopilot.msg.commander_events import ACCEPTED
from autopilot.msg.fault import (
    FAILURE_UNIT_SENSOR_ACCEL,
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_MAG,
)
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.failures import FAILURE_TYPE_GARBAGE, FAILURE_TYPE_OFF, FAILURE_TYPE_WRONG

try:
    from tests.unit.test_failure_injection import send_command
    from tests.unit.test_vehicle_estimation import hover_plan
except ImportError:  # collected with tests/unit as the import root
    from test_failure_injection import send_command  # type: ignore[no-redef]
    from test_vehicle_estimation import hover_plan  # type: ignore[no-redef]

MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_INJECT_FAILURE = 420
FORCE = 21196.0


def h_err(v: Vehicle) -> float:
    e, p = v.estimator.current().pos_ned_m, v.plant.pos_ned_m
    return math.hypot(e[0] - p[0], e[1] - p[1])


def test_ten_minutes_at_rest_without_gnss_stay_within_5_m() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.params.set("SYS_FAILURE_EN", 1)
    v.run_for(5.0)
    assert v.estimator.current().local_position_valid
    cmd = (MAV_CMD_INJECT_FAILURE, FAILURE_UNIT_SENSOR_GPS, FAILURE_TYPE_OFF, 0)
    assert send_command(v, *cmd) == ACCEPTED
    worst_h = worst_v = 0.0
    for _ in range(60):  # 10 minutes, checked every 10 s
        v.run_for(10.0)
        est = v.estimator.current()
        worst_h = max(worst_h, h_err(v))
        worst_v = max(worst_v, abs(est.pos_ned_m[2] - v.plant.pos_ned_m[2]))
        assert v.commander.landed
        assert math.hypot(*est.vel_ned_m_s) < 0.2
        # honest: without aiding the position is not declared valid
        assert not est.local_position_valid
    print(f"10 min at rest without GNSS: error <= {worst_h:.2f} m, vertical <= {worst_v:.2f} m")
    assert worst_h <= 5.0
    assert worst_v <= 3.0


def test_forced_disarm_at_15_m_estimate_follows_to_the_ground_and_rearm_waits(
    tmp_path: Path,
) -> None:
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.preload_plan(hover_plan(tmp_path / "hover.plan", 15.0))
    v.run_for(30.0)
    assert v.commander.armed and abs(v.truth_altitude_m() - 15.0) < 2.0
    assert send_command(v, MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE) == ACCEPTED
    assert not v.commander.armed
    while not v.plant.on_ground:
        v.tick()
    t_touch_us = v.now_us
    # the estimate catches up within a second of touchdown (EKF2 bad vertical accel: gate
    # limited fusion, then a height reset after 0.5 s of "falling")
    v.run_for(1.0)
    worst = 0.0
    refused = None
    for k in range(50):  # the next 10 s on the ground
        v.run_for(0.2)
        est = v.estimator.current()
        worst = max(worst, abs(est.pos_ned_m[2] - v.plant.pos_ned_m[2]))
        if k == 0:
            refused = v.commander.arming_refusal(est, v.now_us)
            result = send_command(v, MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            # a re-arm is accepted exactly when the estimate is healthy (the IMU sees the
            # touchdown impact, sim/collision.py, so the estimate usually stays consistent;
            # when it does not, the EKF's bad-vertical-accel guard refuses)
            assert (result == ACCEPTED) == (refused is None)
            if result == ACCEPTED:
                assert send_command(v, MAV_CMD_COMPONENT_ARM_DISARM, 0.0) == ACCEPTED
    print(f"after the kill: |estimated - true altitude| <= {worst:.2f} m on the ground")
    print(f"(from 1 s after touchdown at {t_touch_us / 1e6:.1f} s); refusal: {refused}")
    assert worst < 3.0
    assert v.commander.landed
    # once the fault has cleared the estimate is healthy: arming is allowed, home on the ground
    v.run_for(5.0)
    assert v.commander.arming_refusal(v.estimate, v.now_us) is None
    assert send_command(v, MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == ACCEPTED
    assert abs(v.commander.home_ned_m[2] - v.plant.pos_ned_m[2]) < 1.0


@pytest.mark.parametrize(
    ("unit", "failure_type", "reason"),
    [
        (FAILURE_UNIT_SENSOR_BARO, FAILURE_TYPE_WRONG, "height"),
        (FAILURE_UNIT_SENSOR_ACCEL, FAILURE_TYPE_GARBAGE, "vertical acceleration"),
        (FAILURE_UNIT_SENSOR_MAG, FAILURE_TYPE_GARBAGE, "heading"),
    ],
)
def test_no_arming_on_an_unhealthy_estimate(unit: int, failure_type: int, reason: str) -> None:
    # on the ground, healthy; then a sensor goes bad: the EKF's preflight checks (PX4's
    # innovation limits, the bad-vertical-accel guard) refuse arming, naming the estimate
    v = Vehicle(VehicleConfig(links=1))
    v.run_for(15.0)
    assert v.commander.arming_refusal(v.estimate, v.now_us) is None
    v.params.set("SYS_FAILURE_EN", 1)
    assert send_command(v, MAV_CMD_INJECT_FAILURE, unit, failure_type, 0) == ACCEPTED
    refusal = None
    for _ in range(10):  # the checks smooth innovations over 1 s: refused within 2 s
        v.run_for(0.2)
        refusal = v.commander.arming_refusal(v.estimate, v.now_us)
        if refusal is not None:
            break
    assert refusal is not None and reason in refusal
    assert send_command(v, MAV_CMD_COMPONENT_ARM_DISARM, 1.0) != ACCEPTED
    assert not v.commander.armed

"""The vehicle's battery and ESC wiring: the stack flies on measured voltage and an
estimated charge, reports those (not truth), and the always-on motor-failure detector stays
quiet through a whole healthy mission."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import open_field_scenario, standard_mission
from sim.battery import state_of_charge
from sim.world import load_scenario
from tests.unit.test_vehicle_failsafes import (
    AUTO_LAND,
    FAILURE_UNIT_BATTERY,
    FAILURE_WRONG,
    INJECT_FAILURE,
    flying_mission,
    said_yet,
)


def true_charge(v: Vehicle) -> float:
    return state_of_charge(v.config.vehicle.battery, v.plant.charge_used_c)


def test_the_battery_failsafe_acts_on_the_estimate_not_on_the_pack() -> None:
    # BAT1_CAPACITY set to 100 mAh while the pack holds 5400: after ~20 s of flight at
    # ~17 A the count says ~95 mAh drawn, 1 - 95 / 100 = 0.05 left; the true pack is at 0.97
    v, gcs = flying_mission(COM_LOW_BAT_ACT=2)
    gcs.param_set("BAT1_CAPACITY", 100.0)
    assert gcs.fly(15.0, until=lambda: said_yet(gcs, "Failsafe:"))
    assert true_charge(v) > 0.95
    assert v.battery_estimator.remaining_frac < 0.07
    assert gcs.failsafe_texts()[0].startswith("Failsafe: ")
    assert "battery" in gcs.failsafe_texts()[0]
    gcs.fly(1.0)
    assert gcs.mode == AUTO_LAND


def test_telemetry_reports_the_measurement_and_the_estimate() -> None:
    v, gcs = flying_mission()
    be = v.battery_estimator
    # 20 s of flight at ~17 A: ~95 mAh; the stack's count agrees with the charge the pack gave
    assert 50.0 < be.discharged_mah < 200.0
    assert be.discharged_mah == pytest.approx(v.plant.charge_used_c / 3.6, rel=0.05)
    full_v = v.battery_estimator.voltage_filtered_v
    assert gcs.command(INJECT_FAILURE, FAILURE_UNIT_BATTERY, FAILURE_WRONG) == 0
    gcs.fly(0.5)  # the pack lost half its charge; the estimate has not caught up yet
    st = v.telemetry.sys_status(v.now_us)
    assert st.voltage_battery == round(be.voltage_filtered_v * 1000)
    assert st.current_battery == round(be.current_filtered_a * 100)
    assert st.battery_remaining == round(be.remaining_frac * 100)
    assert st.battery_remaining > round(true_charge(v) * 100) + 10  # not the truth
    # the reported voltage is the filtered reading (tau 1 s): it lags the pack's drop
    assert v.plant.battery_voltage_v < be.voltage_filtered_v < full_v
    bs = v.telemetry.build(mav.MAVLINK_MSG_ID_BATTERY_STATUS, v.now_us)
    assert bs is not None
    assert bs.voltages[:4] == [round(be.voltage_filtered_v / 4 * 1000)] * 4
    assert bs.voltages[4] == 65535
    assert bs.current_consumed == round(be.discharged_mah)
    assert bs.battery_remaining == st.battery_remaining


def test_a_whole_standard_mission_without_failures_has_no_motor_failure_detection(
    tmp_path: Path,
) -> None:
    # the bench's mission (~330 s: take-off, five 240 m legs, RTL) on the open field
    cfg = VehicleConfig(auto_start=True, links=1, scenario=load_scenario(open_field_scenario()))
    v = Vehicle(cfg)
    v.preload_plan(standard_mission(tmp_path / "m.plan"))
    frames = 0
    last = v.esc
    while not v.landed_and_disarmed and v.now_us < 600_000_000:
        v.tick()
        if v.esc is not last:
            last = v.esc
            frames += 1
            # checked on every frame while armed: the detector's state resets on disarm
            assert v.motor_fd.mask == 0 and v.motor_fd.detected_at_us < 0, v.now_us
            assert not v.motor_fd.land_requested
    assert v.landed_and_disarmed
    flown_s = v.now_us / 1e6
    assert flown_s > 300.0
    assert frames == pytest.approx(25 * flown_s, abs=2)  # ESC telemetry at 25 Hz throughout
    assert v.cascade.failed_motor_mask == 0
    # and the charge the stack counted agrees with the pack after the whole flight
    assert v.battery_estimator.remaining_frac == pytest.approx(true_charge(v), abs=0.02)
    assert math.isfinite(v.battery_estimator.voltage_filtered_v)

"""The simulator's side of failure injection: what it can produce, the state it keeps, the
wrappers it puts around the sensors, and the adapter that wires it into a vehicle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.fault import (
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_SLOW,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
    FAILURE_UNIT_SENSOR_ACCEL,
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SENSOR_MAG,
    FAILURE_UNIT_SENSOR_OPTICAL_FLOW,
    FAILURE_UNIT_SYSTEM_BATTERY,
    FAILURE_UNIT_SYSTEM_MOTOR,
    FAILURE_UNIT_SYSTEM_RC_SIGNAL,
    FaultSink,
)
from autopilot.msg.sensors import GPS_FIX_TYPE_NO_FIX
from autopilot.sitl.fault_adapter import VehicleFaults
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.failures import FailingGnss, FailingSensors, SensorFailureState
from sim.fault_injector import SUPPORTED, FaultInjector, can_produce
from sim.gnss_receiver import GnssReceiver, GnssReceiverParams
from sim.plant import initial_state
from sim.sensors import SensorParams, SensorSuite
from sim.vehicle_params import DEFAULT_VEHICLE
from sim.world import World, default_scenario

GPS, BARO, MAG, GYRO, ACCEL = (
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_MAG,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SENSOR_ACCEL,
)
MOTOR, BATTERY = FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_UNIT_SYSTEM_BATTERY
OK, OFF, STUCK, GARBAGE, WRONG = (
    FAILURE_TYPE_OK,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_WRONG,
)


def _injector() -> FaultInjector:
    return FaultInjector(np.random.default_rng(0))


def test_the_documented_table() -> None:
    # sim/fault_injector.py's docstring, row by row
    assert {
        GPS: {OFF, STUCK, WRONG},
        BARO: {OFF, STUCK, GARBAGE, WRONG},
        MAG: {OFF, STUCK, GARBAGE},
        GYRO: {OFF, STUCK, GARBAGE},
        ACCEL: {OFF, STUCK, GARBAGE},
        MOTOR: {OFF},
        BATTERY: {WRONG},
    } == SUPPORTED


@pytest.mark.parametrize(
    ("unit", "ftype", "instance", "ok"),
    [
        (GPS, WRONG, 1, True),
        (GPS, GARBAGE, 0, False),  # not simulated
        (GPS, OFF, 2, False),  # one receiver only
        (BARO, OK, 0, True),  # OK for every simulated unit
        (BARO, FAILURE_TYPE_SLOW, 0, False),
        (FAILURE_UNIT_SENSOR_OPTICAL_FLOW, OFF, 0, False),  # none fitted
        (FAILURE_UNIT_SENSOR_OPTICAL_FLOW, OK, 0, False),  # not even to clear it
        (FAILURE_UNIT_SYSTEM_RC_SIGNAL, OFF, 0, False),
        (MOTOR, OFF, 0, True),  # all six
        (MOTOR, OFF, 6, True),
        (MOTOR, OFF, 7, False),  # a hexacopter
        (MOTOR, STUCK, 1, False),
        (BATTERY, WRONG, 0, True),
        (BATTERY, WRONG, 2, False),
    ],
)
def test_what_can_be_produced(unit: int, ftype: int, instance: int, ok: bool) -> None:
    assert can_produce(unit, ftype, instance) is ok
    inj = _injector()
    assert inj.inject(unit, ftype, instance) is ok


def test_is_a_fault_sink() -> None:
    sink: FaultSink = _injector()  # structurally a FaultSink (mypy on this file checks it)
    assert sink.inject(GPS, OFF, 0)


def test_an_unproducible_failure_changes_nothing() -> None:
    inj = _injector()
    assert not inj.inject(GPS, GARBAGE, 0)
    assert not inj.inject(MOTOR, OFF, 7)
    assert not inj.inject(BATTERY, OFF, 0)
    assert not inj.active and not inj.sensors_touched and inj.motors_failed == 0
    assert inj.sensors == SensorFailureState()
    s = initial_state(DEFAULT_VEHICLE)
    assert inj.drain_battery(s, 18000.0) is s


def test_sensor_failures_set_their_field_and_ok_clears_it() -> None:
    inj = _injector()
    assert inj.inject(BARO, OK, 0)  # clearing a healthy sensor: accepted, nothing in force
    assert not inj.active and inj.sensors_touched and not inj.sensors.any
    assert inj.inject(GPS, STUCK, 1)
    assert inj.inject(GYRO, GARBAGE, 0)
    assert (inj.sensors.gps, inj.sensors.gyro, inj.sensors.baro) == (STUCK, GARBAGE, OK)
    assert inj.active
    assert inj.inject(GPS, OK, 0) and inj.inject(GYRO, OK, 0)
    assert not inj.sensors.any
    assert inj.active  # "a failure has happened in this flight" stays set


def test_motor_mask_follows_fail_and_restore() -> None:
    inj = _injector()
    assert inj.inject(MOTOR, OFF, 3) and inj.motors_failed == 0b000100
    assert inj.inject(MOTOR, OFF, 5) and inj.motors_failed == 0b010100
    assert inj.inject(MOTOR, OK, 3) and inj.motors_failed == 0b010000
    assert inj.inject(MOTOR, OFF, 0) and inj.motors_failed == 0b111111
    assert inj.inject(MOTOR, OK, 0) and inj.motors_failed == 0


def test_each_battery_wrong_loses_half_the_charge_then_remaining() -> None:
    inj = _injector()
    s = replace(initial_state(DEFAULT_VEHICLE), charge_used_c=3000.0)
    assert inj.inject(BATTERY, WRONG, 0) and inj.inject(BATTERY, WRONG, 0)
    # 18000 C: remaining 15000 -> used 3000 + 7500 = 10500; remaining 7500 -> + 3750 = 14250
    drained = inj.drain_battery(s, 18000.0)
    assert drained.charge_used_c == 14250.0
    assert inj.drain_battery(drained, 18000.0) is drained  # applied once
    assert inj.inject(BATTERY, OK, 0)  # nothing to restore: a lost charge stays lost
    assert inj.drain_battery(drained, 18000.0) is drained


def test_wrap_sensors_wraps_once_and_the_wrappers_read_the_state() -> None:
    inj = _injector()
    home = PX4_SITL_HOME
    suite = SensorSuite(SensorParams(), home, np.random.default_rng(1))
    rx = GnssReceiver(GnssReceiverParams(), World(default_scenario()), np.random.default_rng(2))
    s = initial_state(DEFAULT_VEHICLE)
    w_suite, w_rx = inj.wrap_sensors(suite, rx, home, (None, None, None, None))
    assert isinstance(w_suite, FailingSensors) and w_suite.inner is suite
    assert isinstance(w_rx, FailingGnss) and w_rx.inner is rx
    assert inj.wrap_sensors(w_suite, w_rx, home, (None, None, None, None)) == (w_suite, w_rx)
    assert inj.inject(GPS, OFF, 0)
    fixes = [w_rx.gnss(s, t) for t in range(0, 1_000_000, 4000)]
    got = [f for f in fixes if f is not None]
    assert got and all(f.fix_type == GPS_FIX_TYPE_NO_FIX for f in got)


# --- the adapter: the simulator's injector wired into one vehicle ----------------------------
def test_the_adapter_puts_each_effect_into_the_vehicle() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.run_for(0.5)
    faults = v.failures
    assert isinstance(faults, VehicleFaults)
    plain_sensors, plain_rx = v.sensors, v.gnss_receiver
    assert not faults.inject(GPS, GARBAGE, 0)  # not produced: nothing touched
    assert v.sensors is plain_sensors and not faults.active
    assert faults.inject(MOTOR, OFF, 2)
    assert v.failed_motor_mask == faults.motors_failed == 0b000010 and faults.active
    cap_c = v.config.vehicle.battery.capacity_ah * 3600.0
    used = v.plant.charge_used_c
    assert faults.inject(BATTERY, WRONG, 0)
    assert v.plant.charge_used_c == pytest.approx(used + 0.5 * (cap_c - used))
    assert v.sensors is plain_sensors  # no sensor unit yet: no wrapper
    assert faults.inject(MAG, STUCK, 0)
    assert isinstance(v.sensors, FailingSensors) and v.sensors.inner is plain_sensors
    assert isinstance(v.gnss_receiver, FailingGnss) and v.gnss_receiver.inner is plain_rx
    before = v.mag.field_body_gauss
    v.run_for(0.5)
    assert v.mag.field_body_gauss == before  # stuck: the last sample's field, stamped anew
    assert v.mag.time_us > v.now_us - 30_000

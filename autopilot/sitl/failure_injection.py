"""MAV_CMD_INJECT_FAILURE (420): the COMMAND_ACK it gets and the failures it switches on.

Parameters as MAVSDK's failure plugin sends them: param1 FAILURE_UNIT, param2 FAILURE_TYPE,
param3 instance (PX4: 0 = every instance, 1.. = that one). The answer follows PX4:
DENIED while SYS_FAILURE_EN = 0, UNSUPPORTED for a unit/type this simulator cannot
produce, ACCEPTED otherwise; FAILURE_TYPE_OK clears a unit. Simulated here:

=============  ===============================  =========================================
unit           types                            effect (sim/failures.py)
=============  ===============================  =========================================
GPS (4)        OFF, STUCK, WRONG                no fix / last fix repeated / 71 m off
BARO (3)       OFF, STUCK, GARBAGE, WRONG       stale / frozen / random / 10 m high
MAG (2)        OFF, STUCK, GARBAGE              stale / frozen / random
GYRO (0)       OFF, STUCK, GARBAGE              IMU stale / gyro frozen / random
ACCEL (1)      OFF, STUCK, GARBAGE              IMU stale / accel frozen / random
MOTOR (101)    OFF (instance 1..6, 0 = all)     rotor gets no power (plant mask)
BATTERY (100)  WRONG                            half the remaining charge lost at once
=============  ===============================  =========================================

Every sensor exists once, so instance 0 and 1 name it and any other is UNSUPPORTED.
This is the *simulator's* side (PX4: FailureInjector + the simulator); the autopilot only
learns of a failure through its sensors (autopilot/commander/motor_failure_detector.py for motors).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    SEV_CRITICAL,
    SEV_INFO,
    SEV_WARNING,
    UNSUPPORTED,
    CommandOutcome,
)
from autopilot.params.registry import ParamStore
from sim.failures import (
    BATTERY_WRONG_LOSS_FRACTION,
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
    FailingGnss,
    FailingSensors,
    SensorFailureState,
    battery_drop,
    motor_mask,
)

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle

MAV_CMD_INJECT_FAILURE = 420

# MAVLink FAILURE_UNIT
FAILURE_UNIT_SENSOR_GYRO = 0
FAILURE_UNIT_SENSOR_ACCEL = 1
FAILURE_UNIT_SENSOR_MAG = 2
FAILURE_UNIT_SENSOR_BARO = 3
FAILURE_UNIT_SENSOR_GPS = 4
FAILURE_UNIT_SYSTEM_BATTERY = 100
FAILURE_UNIT_SYSTEM_MOTOR = 101

N_MOTORS = 6

_OFF, _STUCK, _GARBAGE, _WRONG = (
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_WRONG,
)
SUPPORTED: dict[int, frozenset[int]] = {
    FAILURE_UNIT_SENSOR_GPS: frozenset({_OFF, _STUCK, _WRONG}),
    FAILURE_UNIT_SENSOR_BARO: frozenset({_OFF, _STUCK, _GARBAGE, _WRONG}),
    FAILURE_UNIT_SENSOR_MAG: frozenset({_OFF, _STUCK, _GARBAGE}),
    FAILURE_UNIT_SENSOR_GYRO: frozenset({_OFF, _STUCK, _GARBAGE}),
    FAILURE_UNIT_SENSOR_ACCEL: frozenset({_OFF, _STUCK, _GARBAGE}),
    FAILURE_UNIT_SYSTEM_MOTOR: frozenset({_OFF}),
    FAILURE_UNIT_SYSTEM_BATTERY: frozenset({_WRONG}),
}
"""Unit -> the FAILURE_TYPEs simulated for it (FAILURE_TYPE_OK is always accepted)."""

_SENSOR_FIELD = {
    FAILURE_UNIT_SENSOR_GYRO: "gyro",
    FAILURE_UNIT_SENSOR_ACCEL: "accel",
    FAILURE_UNIT_SENSOR_MAG: "mag",
    FAILURE_UNIT_SENSOR_BARO: "baro",
    FAILURE_UNIT_SENSOR_GPS: "gps",
}
_UNIT_NAME = {
    **_SENSOR_FIELD,
    FAILURE_UNIT_SYSTEM_MOTOR: "motor",
    FAILURE_UNIT_SYSTEM_BATTERY: "battery",
}
_TYPE_NAME = {0: "ok", 1: "off", 2: "stuck", 3: "garbage", 4: "wrong"}


def _as_int(v: float) -> int | None:
    return round(v) if math.isfinite(v) and abs(v) < 2**31 else None


def decide(req: CommandRequest, enabled: bool) -> CommandOutcome:
    """The COMMAND_ACK (and STATUSTEXT) for one INJECT_FAILURE, without acting on it."""
    if not enabled:
        return CommandOutcome(
            DENIED, "Failure injection disabled (SYS_FAILURE_EN = 0)", SEV_WARNING
        )
    unit = _as_int(req.params[0])
    ftype = _as_int(req.params[1])
    instance = _as_int(req.params[2]) if math.isfinite(req.params[2]) else 0
    if unit is None or ftype is None or instance is None or unit not in SUPPORTED:
        return CommandOutcome(UNSUPPORTED, "Failure injection: unit not simulated", SEV_WARNING)
    if ftype != FAILURE_TYPE_OK and ftype not in SUPPORTED[unit]:
        return CommandOutcome(UNSUPPORTED, "Failure injection: type not simulated", SEV_WARNING)
    top = N_MOTORS if unit == FAILURE_UNIT_SYSTEM_MOTOR else 1
    if not 0 <= instance <= top:
        return CommandOutcome(UNSUPPORTED, "Failure injection: no such instance", SEV_WARNING)
    what = f"{_UNIT_NAME[unit]}{'' if instance == 0 else f' {instance}'}"
    if ftype == FAILURE_TYPE_OK:
        return CommandOutcome(ACCEPTED, f"Failure injection: {what} restored", SEV_INFO)
    return CommandOutcome(ACCEPTED, f"Failure injected: {what} {_TYPE_NAME[ftype]}", SEV_CRITICAL)


class FailureInjection:
    """The failures in force, and the command that changes them.

    ``active`` is the one attribute the vehicle's tick checks: False (the usual case)
    means no failure has ever been injected in this flight and nothing here runs."""

    __slots__ = ("_params", "_seed", "active", "motors_failed", "sensors")

    def __init__(self, params: ParamStore, seed: int = 0) -> None:
        self._params = params
        self._seed = seed
        self.active = False
        self.sensors = SensorFailureState()
        self.motors_failed = 0
        """Motors with no power (bit i = motor i+1): the plant's failed_motor_mask."""

    @property
    def enabled(self) -> bool:
        p = self._params
        return "SYS_FAILURE_EN" in p and p.get_int("SYS_FAILURE_EN") == 1

    def handle(self, req: CommandRequest, vehicle: Vehicle) -> CommandOutcome:
        """Answer an INJECT_FAILURE and, when accepted, apply it to ``vehicle``."""
        out = decide(req, self.enabled)
        if out.result != ACCEPTED:
            return out
        unit = round(req.params[0])
        ftype = round(req.params[1])
        instance = round(req.params[2]) if math.isfinite(req.params[2]) else 0
        if unit == FAILURE_UNIT_SYSTEM_MOTOR:
            self.motors_failed = motor_mask(self.motors_failed, instance, ftype == _OFF, N_MOTORS)
            vehicle.failed_motor_mask = self.motors_failed
        elif unit == FAILURE_UNIT_SYSTEM_BATTERY:
            if ftype == _WRONG:
                capacity_c = vehicle.config.vehicle.battery.capacity_ah * 3600.0
                vehicle.plant = battery_drop(vehicle.plant, capacity_c, BATTERY_WRONG_LOSS_FRACTION)
        else:
            setattr(self.sensors, _SENSOR_FIELD[unit], ftype)
            self._wrap_sensors(vehicle)
        self.active = self.active or ftype != FAILURE_TYPE_OK
        return out

    def _wrap_sensors(self, vehicle: Vehicle) -> None:
        """Put the failing wrapper around the vehicle's sensors once (kept afterwards, so
        OFF/STUCK remember the samples delivered before)."""
        if isinstance(vehicle.sensors, FailingSensors):
            return
        rng = np.random.default_rng([self._seed, MAV_CMD_INJECT_FAILURE])
        last = (vehicle.imu, vehicle.baro, vehicle.mag, vehicle.gnss)
        vehicle.sensors = FailingSensors(vehicle.sensors, self.sensors, rng, last)
        vehicle.gnss_receiver = FailingGnss(
            vehicle.gnss_receiver, self.sensors, vehicle.config.home, vehicle.gnss
        )

"""The simulator's side of MAV_CMD_INJECT_FAILURE: which failures it can produce, and their state.

The flight stack (autopilot/commander/failure_injection.py) decides the COMMAND_ACK and
hands an allowed request to a :class:`~autopilot.msg.fault.FaultSink`; :class:`FaultInjector`
is that sink's simulator half. Simulated (effects in sim/failures.py):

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

FAILURE_TYPE_OK is accepted for every unit above (it clears it). Every sensor exists once,
so instance 0 and 1 name it and any other cannot be produced.

The injector only keeps the failures in force; the composition root
(autopilot/sitl/fault_adapter.py) puts them into the vehicle's parts: it swaps in the
failing sensor wrappers (:meth:`FaultInjector.wrap_sensors`), gives the plant step
:attr:`FaultInjector.motors_failed` and applies :meth:`FaultInjector.drain_battery`.
"""

from __future__ import annotations

import numpy as np

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.fault import (
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
    FAILURE_UNIT_SENSOR_ACCEL,
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SENSOR_MAG,
    FAILURE_UNIT_SYSTEM_BATTERY,
    FAILURE_UNIT_SYSTEM_MOTOR,
)
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from sim.failures import (
    BATTERY_WRONG_LOSS_FRACTION,
    FailingGnss,
    FailingSensors,
    SensorFailureState,
    battery_drop,
    motor_mask,
)
from sim.gnss_receiver import GnssReceiver, GnssSource
from sim.plant import PlantState
from sim.sensors import SampleSource, SensorSuite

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

SENSOR_FIELD = {
    FAILURE_UNIT_SENSOR_GYRO: "gyro",
    FAILURE_UNIT_SENSOR_ACCEL: "accel",
    FAILURE_UNIT_SENSOR_MAG: "mag",
    FAILURE_UNIT_SENSOR_BARO: "baro",
    FAILURE_UNIT_SENSOR_GPS: "gps",
}
"""Sensor unit -> its field in :class:`~sim.failures.SensorFailureState`."""

LastSamples = tuple[ImuSample | None, BaroSample | None, MagSample | None, GnssFix | None]


def can_produce(unit: int, failure_type: int, instance: int, n_motors: int = N_MOTORS) -> bool:
    """Whether this simulator has ``failure_type`` for ``unit`` and that ``instance``."""
    types = SUPPORTED.get(unit)
    if types is None or (failure_type != FAILURE_TYPE_OK and failure_type not in types):
        return False
    top = n_motors if unit == FAILURE_UNIT_SYSTEM_MOTOR else 1
    return 0 <= instance <= top


class FaultInjector:
    """The failures in force in the simulated vehicle (a :class:`FaultSink`).

    ``active`` is False until a failure other than FAILURE_TYPE_OK has been injected: a
    healthy run never wraps its sensors and pays nothing for failure injection."""

    __slots__ = (
        "_charge_loss_pending",
        "_n_motors",
        "_rng",
        "active",
        "motors_failed",
        "sensors",
        "sensors_touched",
    )

    def __init__(self, rng: np.random.Generator, n_motors: int = N_MOTORS) -> None:
        """``rng``: the failing sensors' GARBAGE draws (used only once a sensor fails)."""
        self._rng = rng
        self._n_motors = n_motors
        self.active = False
        self.sensors = SensorFailureState()
        """FAILURE_TYPE per sensor, read by the wrappers on every sample."""
        self.sensors_touched = False
        """A sensor unit was injected (even OK): the sensors must be wrapped from now on."""
        self.motors_failed = 0
        """Motors with no power (bit i = motor i+1): the plant's failed_motor_mask."""
        self._charge_loss_pending = 0
        """BATTERY WRONG injections not yet applied to the plant (see drain_battery)."""

    def inject(self, unit: int, failure_type: int, instance: int) -> bool:
        """Put the failure in force (or clear it); False, changing nothing, when it cannot
        be produced."""
        if not can_produce(unit, failure_type, instance, self._n_motors):
            return False
        if unit == FAILURE_UNIT_SYSTEM_MOTOR:
            off = failure_type == FAILURE_TYPE_OFF
            self.motors_failed = motor_mask(self.motors_failed, instance, off, self._n_motors)
        elif unit == FAILURE_UNIT_SYSTEM_BATTERY:
            if failure_type == FAILURE_TYPE_WRONG:
                self._charge_loss_pending += 1
        else:
            setattr(self.sensors, SENSOR_FIELD[unit], failure_type)
            self.sensors_touched = True
        self.active = self.active or failure_type != FAILURE_TYPE_OK
        return True

    def drain_battery(self, state: PlantState, capacity_c: float) -> PlantState:
        """The plant with every pending BATTERY WRONG applied (each loses
        BATTERY_WRONG_LOSS_FRACTION of the charge then remaining); ``state`` when none."""
        while self._charge_loss_pending:
            self._charge_loss_pending -= 1
            state = battery_drop(state, capacity_c, BATTERY_WRONG_LOSS_FRACTION)
        return state

    def wrap_sensors(
        self, suite: SampleSource, receiver: GnssSource, origin: GeoOrigin, last: LastSamples
    ) -> tuple[SampleSource, GnssSource]:
        """The suite and receiver with the failing wrappers around them (once: already
        wrapped parts come back as they are, so OFF/STUCK keep the samples delivered before).

        ``last``: the samples delivered before the wrap (what OFF / STUCK hold on to)."""
        if not isinstance(suite, FailingSensors):
            assert isinstance(suite, SensorSuite), "only a healthy suite is wrapped"
            suite = FailingSensors(suite, self.sensors, self._rng, last)
        if not isinstance(receiver, FailingGnss):
            assert isinstance(receiver, GnssReceiver), "only a healthy receiver is wrapped"
            receiver = FailingGnss(receiver, self.sensors, origin, last[3])
        return suite, receiver

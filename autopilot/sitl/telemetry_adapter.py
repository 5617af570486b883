"""The composition root's side of telemetry: the stack's state as a ``TelemetryView``.

``StackTelemetryView`` hands telemetry the flight stack's objects and the sensor messages
the stack received, and nothing of the simulator: no plant, world, receiver internals or
wind truth. The one exception is the battery, which has no monitor in the stack yet:
``PlantBattery`` reads the plant's charge and voltage as telemetry always did, behind
``BatteryView``, so that a battery monitor/estimator replaces it here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.lib.geodesy import GeoOrigin
from autopilot.mavlink.telemetry.vibration import VibrationMonitor
from autopilot.mavlink.telemetry.view import (
    CommanderView,
    ControllerView,
    EstimatorView,
    WindView,
)
from autopilot.msg.estimate import Estimate
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from autopilot.msg.setpoint import Setpoint

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle


class PlantBattery:
    """BatteryView over the plant's battery state (truth: to be replaced by the stack's
    battery monitor + estimator)."""

    __slots__ = ("_capacity_c", "_cells", "_v")

    def __init__(self, vehicle: Vehicle) -> None:
        self._v = vehicle
        bp = vehicle.config.vehicle.battery
        self._capacity_c = bp.capacity_ah * 3600.0
        self._cells = bp.cells

    @property
    def voltage_v(self) -> float:
        return self._v.plant.battery_voltage_v

    @property
    def current_a(self) -> float:
        return self._v.plant.battery_current_a

    @property
    def consumed_mah(self) -> float:
        return self._v.plant.charge_used_c / 3.6  # 1 mAh = 3.6 C

    @property
    def cells(self) -> int:
        return self._cells

    def remaining_frac(self) -> float:
        used = self._v.plant.charge_used_c / self._capacity_c
        return max(0.0, min(1.0, 1.0 - used))


class StackTelemetryView:
    """TelemetryView over a running Vehicle's flight stack (see the module docstring)."""

    __slots__ = ("_clock", "_estimator", "_v", "battery", "estimate", "vibration")

    def __init__(self, vehicle: Vehicle, vibration: VibrationMonitor) -> None:
        self._v = vehicle
        self._clock = vehicle.clock
        self._estimator = vehicle.estimator
        self.estimate: Callable[[], Estimate] = vehicle.estimator.latest
        """The estimate of the last outer-loop tick (see NavEstimator.latest)."""
        self.vibration = vibration
        self.battery = PlantBattery(vehicle)

    @property
    def sysid(self) -> int:
        return self._v.config.sysid

    @property
    def origin(self) -> GeoOrigin:
        return self._v.config.home

    @property
    def now_us(self) -> int:
        return self._clock.now_us

    @property
    def imu(self) -> ImuSample:
        return self._v.imu

    @property
    def baro(self) -> BaroSample:
        return self._v.baro

    @property
    def mag(self) -> MagSample:
        return self._v.mag

    @property
    def gnss(self) -> GnssFix | None:
        return self._v.gnss

    @property
    def setpoint(self) -> Setpoint:
        return self._v.setpoint

    @property
    def actuator_duty(self) -> tuple[float, ...]:
        return self._v.duty

    @property
    def commander(self) -> CommanderView:
        return self._v.commander

    @property
    def controller(self) -> ControllerView:
        return self._v.cascade

    @property
    def estimator(self) -> EstimatorView:
        return self._estimator

    @property
    def wind(self) -> WindView:
        return self._v.wind_estimator

    def param(self, name: str) -> float:
        return self._v.params.get(name)

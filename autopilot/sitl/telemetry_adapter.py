"""The composition root's side of telemetry: the stack's state as a ``TelemetryView``.

``StackTelemetryView`` hands telemetry the flight stack's objects and the sensor messages
the stack received, and nothing of the simulator: no plant, world, receiver internals or
wind truth. The battery is the stack's battery estimator (over the simulated power
module's samples), behind ``BatteryView``. The estimator is read through the vehicle at
each call, so a switch of SYS_EST_TRUTH reaches telemetry at once.
"""

from __future__ import annotations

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
    from autopilot.estimation.battery import BatteryEstimator
    from autopilot.params.registry import ParamStore
    from autopilot.sitl.vehicle import Vehicle


class EstimatedBattery:
    """BatteryView over the stack's battery estimator (filtered measured voltage and
    current, counted charge, estimated state of charge; NaN before the first sample)."""

    __slots__ = ("_est", "_params")

    def __init__(self, estimator: BatteryEstimator, params: ParamStore) -> None:
        self._est = estimator
        self._params = params

    @property
    def voltage_v(self) -> float:
        return self._est.voltage_filtered_v

    @property
    def current_a(self) -> float:
        return self._est.current_filtered_a

    @property
    def consumed_mah(self) -> float:
        return self._est.discharged_mah

    @property
    def cells(self) -> int:
        return self._params.get_int("BAT1_N_CELLS")

    def remaining_frac(self) -> float:
        return self._est.remaining_frac


class StackTelemetryView:
    """TelemetryView over a running Vehicle's flight stack (see the module docstring)."""

    __slots__ = ("_clock", "_v", "battery", "vibration")

    def __init__(self, vehicle: Vehicle, vibration: VibrationMonitor) -> None:
        self._v = vehicle
        self._clock = vehicle.clock
        self.vibration = vibration
        self.battery = EstimatedBattery(vehicle.battery_estimator, vehicle.params)

    def estimate(self) -> Estimate:
        """The estimate of the last outer-loop tick (see NavEstimator.latest)."""
        return self._v.estimator.latest()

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
        return self._v.estimator

    @property
    def wind(self) -> WindView:
        return self._v.wind_estimator

    def param(self, name: str) -> float:
        return self._v.params.get(name)

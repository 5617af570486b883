"""Telemetry content, split by concern, over a read-only view of the flight stack.

Public: :class:`VehicleTelemetry` (the links' telemetry source) and the interfaces it
reads (:mod:`.view`); :class:`VibrationMonitor` (the stack's vibration check, fed with
the IMU samples). The per-concern builder modules are private to this package.
"""

from autopilot.mavlink.telemetry.facade import PayloadFn, VehicleTelemetry
from autopilot.mavlink.telemetry.vibration import VibrationMonitor
from autopilot.mavlink.telemetry.view import (
    BatteryView,
    CommanderView,
    ControllerView,
    EstimatorView,
    TelemetryView,
    VibrationView,
    WindView,
)

__all__ = [
    "BatteryView",
    "CommanderView",
    "ControllerView",
    "EstimatorView",
    "PayloadFn",
    "TelemetryView",
    "VehicleTelemetry",
    "VibrationMonitor",
    "VibrationView",
    "WindView",
]

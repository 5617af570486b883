"""The one interface through which the flight stack hands an injected failure to the simulator.

PX4's FailureInjector (in the commander) answers MAV_CMD_INJECT_FAILURE; the simulator is
what makes the failure happen. Here the stack's handler
(:mod:`autopilot.commander.failure_injection`) decides the COMMAND_ACK and, once the
request is allowed and well formed, passes it as a :class:`FaultCommand` to a
:class:`FaultSink`: the simulator's side, wired in by the composition root
(:mod:`autopilot.sitl.fault_adapter`). The sink's answer (can it produce this failure?)
turns into ACCEPTED or UNSUPPORTED. The numbers are MAVLink's FAILURE_UNIT and FAILURE_TYPE
enums, shared by both sides so that neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Protocol

# MAVLink FAILURE_UNIT
FAILURE_UNIT_SENSOR_GYRO: Final = 0
FAILURE_UNIT_SENSOR_ACCEL: Final = 1
FAILURE_UNIT_SENSOR_MAG: Final = 2
FAILURE_UNIT_SENSOR_BARO: Final = 3
FAILURE_UNIT_SENSOR_GPS: Final = 4
FAILURE_UNIT_SENSOR_OPTICAL_FLOW: Final = 5
FAILURE_UNIT_SENSOR_VIO: Final = 6
FAILURE_UNIT_SENSOR_DISTANCE_SENSOR: Final = 7
FAILURE_UNIT_SENSOR_AIRSPEED: Final = 8
FAILURE_UNIT_SYSTEM_BATTERY: Final = 100
FAILURE_UNIT_SYSTEM_MOTOR: Final = 101
FAILURE_UNIT_SYSTEM_SERVO: Final = 102
FAILURE_UNIT_SYSTEM_AVOIDANCE: Final = 103
FAILURE_UNIT_SYSTEM_RC_SIGNAL: Final = 104
FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: Final = 105

# MAVLink FAILURE_TYPE
FAILURE_TYPE_OK: Final = 0
FAILURE_TYPE_OFF: Final = 1
FAILURE_TYPE_STUCK: Final = 2
FAILURE_TYPE_GARBAGE: Final = 3
FAILURE_TYPE_WRONG: Final = 4
FAILURE_TYPE_SLOW: Final = 5
FAILURE_TYPE_DELAYED: Final = 6
FAILURE_TYPE_INTERMITTENT: Final = 7


@dataclass(frozen=True, slots=True)
class FaultCommand:
    """One accepted-for-consideration INJECT_FAILURE, decoded from the command's floats.

    ``instance`` is PX4's: 0 = every instance of the unit, 1.. = that one (motor 3 is 3).
    ``failure_type`` FAILURE_TYPE_OK clears the unit (or that instance)."""

    unit: int
    failure_type: int
    instance: int


class FaultSink(Protocol):
    """The simulator's side of failure injection, as the flight stack sees it."""

    def inject(self, unit: int, failure_type: int, instance: int) -> bool:
        """Make the failure happen (or clear it, for FAILURE_TYPE_OK) and say whether this
        simulator can produce it; False means nothing changed (the stack answers
        UNSUPPORTED)."""
        ...

"""MAV_CMD_INJECT_FAILURE (420): the COMMAND_ACK it gets (PX4's FailureInjector in the commander).

Parameters as MAVSDK's failure plugin sends them: param1 FAILURE_UNIT, param2 FAILURE_TYPE,
param3 instance (PX4: 0 = every instance, 1.. = that one; NaN = 0). The answer follows PX4:

* DENIED while SYS_FAILURE_EN = 0 (nothing reaches the simulator);
* UNSUPPORTED for parameters that name no MAVLink FAILURE_UNIT / FAILURE_TYPE, and for a
  failure the simulator cannot produce (its :class:`~autopilot.msg.fault.FaultSink` says so);
* ACCEPTED otherwise, with a STATUSTEXT ("Failure injected: gps off"); FAILURE_TYPE_OK
  clears the unit ("Failure injection: gps restored").

This module only decides and forwards; what is simulated, and how, is the simulator's
(sim/fault_injector.py has the table). The flight stack learns of a failure only through
its sensors (autopilot/commander/motor_failure_detector.py for motors).
"""

from __future__ import annotations

import math
from typing import Final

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
from autopilot.msg.fault import (
    FAILURE_TYPE_INTERMITTENT,
    FAILURE_TYPE_OK,
    FAILURE_UNIT_SENSOR_ACCEL,
    FAILURE_UNIT_SENSOR_AIRSPEED,
    FAILURE_UNIT_SENSOR_BARO,
    FAILURE_UNIT_SENSOR_DISTANCE_SENSOR,
    FAILURE_UNIT_SENSOR_GPS,
    FAILURE_UNIT_SENSOR_GYRO,
    FAILURE_UNIT_SENSOR_MAG,
    FAILURE_UNIT_SENSOR_OPTICAL_FLOW,
    FAILURE_UNIT_SENSOR_VIO,
    FAILURE_UNIT_SYSTEM_AVOIDANCE,
    FAILURE_UNIT_SYSTEM_BATTERY,
    FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL,
    FAILURE_UNIT_SYSTEM_MOTOR,
    FAILURE_UNIT_SYSTEM_RC_SIGNAL,
    FAILURE_UNIT_SYSTEM_SERVO,
    FaultCommand,
    FaultSink,
)
from autopilot.params.registry import ParamStore

MAV_CMD_INJECT_FAILURE: Final = 420

UNIT_NAME: dict[int, str] = {
    FAILURE_UNIT_SENSOR_GYRO: "gyro",
    FAILURE_UNIT_SENSOR_ACCEL: "accel",
    FAILURE_UNIT_SENSOR_MAG: "mag",
    FAILURE_UNIT_SENSOR_BARO: "baro",
    FAILURE_UNIT_SENSOR_GPS: "gps",
    FAILURE_UNIT_SENSOR_OPTICAL_FLOW: "optical flow",
    FAILURE_UNIT_SENSOR_VIO: "vio",
    FAILURE_UNIT_SENSOR_DISTANCE_SENSOR: "distance sensor",
    FAILURE_UNIT_SENSOR_AIRSPEED: "airspeed",
    FAILURE_UNIT_SYSTEM_BATTERY: "battery",
    FAILURE_UNIT_SYSTEM_MOTOR: "motor",
    FAILURE_UNIT_SYSTEM_SERVO: "servo",
    FAILURE_UNIT_SYSTEM_AVOIDANCE: "avoidance",
    FAILURE_UNIT_SYSTEM_RC_SIGNAL: "rc signal",
    FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: "mavlink signal",
}
"""Every MAVLink FAILURE_UNIT, by the name the STATUSTEXT uses."""
_TYPE_NAME = ("ok", "off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent")


def _as_int(v: float) -> int | None:
    return round(v) if math.isfinite(v) and abs(v) < 2**31 else None


def decode(req: CommandRequest) -> FaultCommand | None:
    """The command's unit, type and instance, or None when they name no MAVLink failure."""
    unit = _as_int(req.params[0])
    ftype = _as_int(req.params[1])
    instance = _as_int(req.params[2]) if math.isfinite(req.params[2]) else 0
    if unit is None or ftype is None or instance is None or instance < 0:
        return None
    if unit not in UNIT_NAME or not FAILURE_TYPE_OK <= ftype <= FAILURE_TYPE_INTERMITTENT:
        return None
    return FaultCommand(unit, ftype, instance)


def describe(cmd: FaultCommand) -> str:
    """ "gps", "motor 3": the unit (and instance) as the STATUSTEXT names it."""
    return f"{UNIT_NAME[cmd.unit]}{'' if cmd.instance == 0 else f' {cmd.instance}'}"


class FailureInjector:
    """Answers INJECT_FAILURE and hands an allowed one to the simulator's :class:`FaultSink`."""

    __slots__ = ("_params", "_sink")

    def __init__(self, params: ParamStore, sink: FaultSink) -> None:
        self._params = params
        self._sink = sink

    @property
    def enabled(self) -> bool:
        """SYS_FAILURE_EN = 1 (read per command: the parameter may change in flight)."""
        p = self._params
        return "SYS_FAILURE_EN" in p and p.get_int("SYS_FAILURE_EN") == 1

    def handle(self, req: CommandRequest) -> CommandOutcome:
        """The COMMAND_ACK (and STATUSTEXT) for one INJECT_FAILURE; the sink is asked only
        when injection is enabled and the parameters name a MAVLink failure."""
        if not self.enabled:
            return CommandOutcome(
                DENIED, "Failure injection disabled (SYS_FAILURE_EN = 0)", SEV_WARNING
            )
        cmd = decode(req)
        if cmd is None:
            return CommandOutcome(UNSUPPORTED, "Failure injection: no such failure", SEV_WARNING)
        what = describe(cmd)
        kind = _TYPE_NAME[cmd.failure_type]
        if not self._sink.inject(cmd.unit, cmd.failure_type, cmd.instance):
            return CommandOutcome(
                UNSUPPORTED, f"Failure injection: {what} {kind} not simulated", SEV_WARNING
            )
        if cmd.failure_type == FAILURE_TYPE_OK:
            return CommandOutcome(ACCEPTED, f"Failure injection: {what} restored", SEV_INFO)
        return CommandOutcome(ACCEPTED, f"Failure injected: {what} {kind}", SEV_CRITICAL)

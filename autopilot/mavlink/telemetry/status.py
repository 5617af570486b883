"""Identity and state: HEARTBEAT, SYS_STATUS, BATTERY_STATUS, EXTENDED_SYS_STATE,
AUTOPILOT_VERSION, SYSTEM_TIME.

The mode and arming state are the commander's; the health bits the stack's own checks
(:mod:`.health`); the battery fields come from the view's battery (a monitor/estimator
plugs in behind :class:`~.view.BatteryView`)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from autopilot import __version__
from autopilot.mavlink.codec import args_packer
from autopilot.mavlink.telemetry.health import sensor_bits
from autopilot.mavlink.telemetry.view import TelemetryView

CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)

_ESS = mav.MAVLink_extended_sys_state_message
_ESS_PACK = _ESS.unpacker.pack
_SYS = mav.MAVLink_sys_status_message
_SYS_PACK = args_packer(_SYS)


def sw_version() -> int:
    """PX4-style flight_sw_version: major<<24 | minor<<16 | patch<<8 | FIRMWARE_VERSION_TYPE."""
    parts = [int(p) for p in __version__.split(".")[:3]]
    major, minor, patch = [*parts, 0, 0, 0][:3]
    return (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_DEV


class StatusTelemetry:
    """Builders of the identity, state and power messages over one view."""

    __slots__ = ("_commander", "v")

    def __init__(self, view: TelemetryView) -> None:
        self.v = view
        self._commander = view.commander

    def heartbeat(self, sim_us: int) -> mav.MAVLink_message:
        c = self._commander
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_HEXAROTOR,
            mav.MAV_AUTOPILOT_PX4,
            c.base_mode,
            c.custom_mode,
            c.system_status,
            3,
        )

    def autopilot_version(self, sim_us: int) -> mav.MAVLink_message:
        uid = 0x4845_5853_0000_0000 | self.v.sysid  # "HEXS" + sysid: unique per instance
        return mav.MAVLink_autopilot_version_message(
            CAPABILITIES,
            sw_version(),
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0x1209,
            0x4858,
            uid,
            [0] * 18,
        )

    def system_time(self, sim_us: int) -> mav.MAVLink_message:
        return mav.MAVLink_system_time_message(0, sim_us // 1000 & 0xFFFFFFFF)

    def _args_sys_status(self, sim_us: int) -> tuple[int, ...]:
        present, enabled, healthy = sensor_bits(self.v)
        b = self.v.battery
        return (
            present,
            enabled,
            healthy,
            200,
            _finite_int(b.voltage_v * 1000, -1),
            _finite_int(b.current_a * 100, -1),
            _percent(b.remaining_frac()),
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def sys_status(self, sim_us: int) -> mav.MAVLink_message:
        return _SYS(*self._args_sys_status(sim_us))

    def payload_sys_status(self, sim_us: int) -> bytes:
        return _SYS_PACK(self._args_sys_status(sim_us))

    def battery_status(self, sim_us: int) -> mav.MAVLink_message:
        b = self.v.battery
        cells = b.cells
        cell_mv = _finite_int(b.voltage_v / cells * 1000, 65535)  # 65535: unknown
        shown = min(cells, 10)  # the message has ten cells
        voltages = [cell_mv] * shown + [65535] * (10 - shown)
        remaining = b.remaining_frac()
        return mav.MAVLink_battery_status_message(
            0,
            mav.MAV_BATTERY_FUNCTION_ALL,
            mav.MAV_BATTERY_TYPE_LIPO,
            2500,
            voltages[:10],
            _finite_int(b.current_a * 100, -1),
            round(b.consumed_mah),
            -1,
            _percent(remaining),
            0,
            mav.MAV_BATTERY_CHARGE_STATE_OK
            if remaining > self.v.param("BAT_LOW_THR")
            else mav.MAV_BATTERY_CHARGE_STATE_LOW,
            [0, 0, 0, 0],
            0,
            0,
        )

    def extended_sys_state(self, sim_us: int) -> mav.MAVLink_message:
        return _ESS(mav.MAV_VTOL_STATE_UNDEFINED, self._commander.landed_state)

    def payload_extended_sys_state(self, sim_us: int) -> bytes:
        return _ESS_PACK(mav.MAV_VTOL_STATE_UNDEFINED, self._commander.landed_state)


def _finite_int(x: float, unknown: int) -> int:
    """``round(x)``, or MAVLink's "unknown" value before the first measurement (NaN)."""
    return round(x) if math.isfinite(x) else unknown


def _percent(frac: float) -> int:
    """A 0..1 fraction in whole percent; -1 (unknown) before the estimator's first sample."""
    return round(frac * 100) if math.isfinite(frac) else -1

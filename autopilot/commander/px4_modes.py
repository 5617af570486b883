"""PX4's flight modes as clients see them: HEARTBEAT custom_mode / base_mode encoding.

Ground stations decode ``custom_mode = main << 16 | sub << 24`` (MAVSDK
``core/px4_custom_mode.hpp``), so the numbers here are PX4's and must not change.
"""

from __future__ import annotations

from enum import Enum
from typing import Final

# PX4_CUSTOM_MAIN_MODE
MAIN_MANUAL: Final = 1
MAIN_ALTCTL: Final = 2
MAIN_POSCTL: Final = 3
MAIN_AUTO: Final = 4
MAIN_ACRO: Final = 5
MAIN_OFFBOARD: Final = 6
MAIN_STABILIZED: Final = 7

# PX4_CUSTOM_SUB_MODE_AUTO
SUB_AUTO_READY: Final = 1
SUB_AUTO_TAKEOFF: Final = 2
SUB_AUTO_LOITER: Final = 3
SUB_AUTO_MISSION: Final = 4
SUB_AUTO_RTL: Final = 5
SUB_AUTO_LAND: Final = 6
SUB_AUTO_FOLLOW_TARGET: Final = 8
SUB_AUTO_PRECLAND: Final = 9

# PX4_CUSTOM_SUB_MODE_POSCTL
SUB_POSCTL_POSCTL: Final = 0
SUB_POSCTL_ORBIT: Final = 1

# MAV_MODE_FLAG bits of HEARTBEAT.base_mode
MODE_FLAG_CUSTOM_MODE_ENABLED: Final = 1
MODE_FLAG_AUTO_ENABLED: Final = 4
MODE_FLAG_GUIDED_ENABLED: Final = 8
MODE_FLAG_STABILIZE_ENABLED: Final = 16
MODE_FLAG_MANUAL_INPUT_ENABLED: Final = 64
MODE_FLAG_SAFETY_ARMED: Final = 128


class FlightMode(Enum):
    """A navigation state the commander can be in; value = (main, sub) as PX4 reports it."""

    MANUAL = (MAIN_MANUAL, 0)
    ALTCTL = (MAIN_ALTCTL, 0)
    POSCTL = (MAIN_POSCTL, SUB_POSCTL_POSCTL)
    ORBIT = (MAIN_POSCTL, SUB_POSCTL_ORBIT)
    ACRO = (MAIN_ACRO, 0)
    STABILIZED = (MAIN_STABILIZED, 0)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    TAKEOFF = (MAIN_AUTO, SUB_AUTO_TAKEOFF)
    LOITER = (MAIN_AUTO, SUB_AUTO_LOITER)
    MISSION = (MAIN_AUTO, SUB_AUTO_MISSION)
    RTL = (MAIN_AUTO, SUB_AUTO_RTL)
    LAND = (MAIN_AUTO, SUB_AUTO_LAND)
    FOLLOW_TARGET = (MAIN_AUTO, SUB_AUTO_FOLLOW_TARGET)

    # Read ``_value_`` (a plain attribute), not ``value`` (an interpreted descriptor call), and
    # hash by identity as members compare (Enum's ``__hash__`` is an interpreted call): the
    # commander and the telemetry ask for modes every tick.
    __hash__ = object.__hash__

    @property
    def main(self) -> int:
        main: int = self._value_[0]
        return main

    @property
    def sub(self) -> int:
        sub: int = self._value_[1]
        return sub

    @property
    def custom_mode(self) -> int:
        return custom_mode(self.main, self.sub)

    @property
    def is_manual(self) -> bool:
        """Modes flown from MANUAL_CONTROL sticks (they need a live stick stream)."""
        return self in _MANUAL

    @property
    def is_auto(self) -> bool:
        return self.main == MAIN_AUTO

    @property
    def needs_global_position(self) -> bool:
        """PX4 refuses these modes (and arming in them) without a global position."""
        return self in _NEEDS_GLOBAL

    @property
    def prevents_arming(self) -> bool:
        """PX4: the vehicle must already be armed to be in these modes."""
        return self in (FlightMode.RTL, FlightMode.LAND)

    @property
    def label(self) -> str:
        return _LABELS[self]


_MANUAL = frozenset(
    {FlightMode.MANUAL, FlightMode.ALTCTL, FlightMode.POSCTL, FlightMode.ACRO,
     FlightMode.STABILIZED}
)  # fmt: skip
_NEEDS_GLOBAL = frozenset(
    {FlightMode.TAKEOFF, FlightMode.LOITER, FlightMode.MISSION, FlightMode.RTL,
     FlightMode.ORBIT, FlightMode.FOLLOW_TARGET}
)  # fmt: skip
_LABELS = {
    FlightMode.MANUAL: "Manual",
    FlightMode.ALTCTL: "Altitude",
    FlightMode.POSCTL: "Position",
    FlightMode.ORBIT: "Orbit",
    FlightMode.ACRO: "Acro",
    FlightMode.STABILIZED: "Stabilized",
    FlightMode.OFFBOARD: "Offboard",
    FlightMode.TAKEOFF: "Takeoff",
    FlightMode.LOITER: "Hold",
    FlightMode.MISSION: "Mission",
    FlightMode.RTL: "Return",
    FlightMode.LAND: "Land",
    FlightMode.FOLLOW_TARGET: "Follow Target",
}
_BY_MAIN_SUB = {m.value: m for m in FlightMode}


def custom_mode(main: int, sub: int) -> int:
    """HEARTBEAT.custom_mode for a PX4 main/sub mode pair."""
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


def decode_custom_mode(value: int) -> tuple[int, int]:
    """(main, sub) from HEARTBEAT.custom_mode."""
    return (value >> 16) & 0xFF, (value >> 24) & 0xFF


def mode_from_main_sub(main: int, sub: int) -> FlightMode | None:
    """The mode DO_SET_MODE asks for, or None when PX4 has no such mode here.

    As PX4: AUTO with sub 0 means MISSION; other main modes ignore the sub mode except
    POSCTL (sub 1 = ORBIT).
    """
    if main == MAIN_AUTO:
        return FlightMode.MISSION if sub == 0 else _BY_MAIN_SUB.get((main, sub))
    if main == MAIN_POSCTL:
        return FlightMode.ORBIT if sub == SUB_POSCTL_ORBIT else FlightMode.POSCTL
    return _BY_MAIN_SUB.get((main, 0))


def mode_from_base_mode(base_mode: int) -> FlightMode | None:
    """DO_SET_MODE without CUSTOM_MODE_ENABLED: PX4's mapping of the standard flags."""
    if base_mode & MODE_FLAG_AUTO_ENABLED:
        return FlightMode.MISSION
    if base_mode & MODE_FLAG_MANUAL_INPUT_ENABLED:
        if base_mode & MODE_FLAG_GUIDED_ENABLED:
            return FlightMode.POSCTL
        if base_mode & MODE_FLAG_STABILIZE_ENABLED:
            return FlightMode.STABILIZED
        return FlightMode.MANUAL
    return None


def base_mode(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode: custom mode always, SAFETY_ARMED when armed, PX4's mode flags."""
    flags = MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= MODE_FLAG_SAFETY_ARMED
    if mode in (FlightMode.MANUAL, FlightMode.ACRO):
        flags |= MODE_FLAG_MANUAL_INPUT_ENABLED
    elif mode in (FlightMode.STABILIZED, FlightMode.ALTCTL):
        flags |= MODE_FLAG_MANUAL_INPUT_ENABLED | MODE_FLAG_STABILIZE_ENABLED
    elif mode is FlightMode.POSCTL:
        flags |= (
            MODE_FLAG_MANUAL_INPUT_ENABLED | MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
        )
    else:  # auto, orbit, offboard
        flags |= MODE_FLAG_AUTO_ENABLED | MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
    return flags

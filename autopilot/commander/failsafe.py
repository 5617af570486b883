"""Failsafe triggers and their parameter tables, as PX4's commander defines them.

The commander owns the mode switches; this module holds what decides *when* and *what*:
the PX4 enumerations of NAV_DLL_ACT, NAV_RCL_ACT, COM_OBL_RC_ACT and COM_LOW_BAT_ACT mapped
to one small set of actions, the battery warning levels, the data-link monitor and the
position-quality monitor. Sources (PX4-Autopilot, src/modules/commander): failsafe/failsafe.cpp
(``fromNavDllOrRclActParam``, ``fromBatteryWarningActParam``, ``fromOffboardLossActParam``),
failsafe/framework.cpp (the Hold -> Return -> Land -> Descend degradation),
Commander.cpp (the GCS heartbeat timeout), HealthAndArmingChecks/checks/estimatorCheck.cpp
(``checkPosVelValidity``: position validity with a 1 s probation before it counts again).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Final, Literal

from autopilot.commander.params import (
    DLL_DISABLED,
    DLL_DISARM,
    DLL_HOLD,
    DLL_LAND,
    DLL_RETURN,
    DLL_TERMINATE,
    LOW_BAT_LAND,
    LOW_BAT_RETURN,
    LOW_BAT_RETURN_OR_LAND,
    OBL_DISARM,
    OBL_HOLD,
    OBL_LAND,
    OBL_RETURN,
    OBL_TERMINATE,
    RCL_DISABLED,
    RCL_DISARM,
    RCL_HOLD,
    RCL_LAND,
    RCL_RETURN,
    RCL_TERMINATE,
)

Action = Literal["none", "warn", "hold", "return", "land", "disarm"]
"""What a failsafe does. ``disarm`` also stands for PX4's Terminate: hexsitl has no separate
flight-termination state, and MAV_CMD_DO_FLIGHTTERMINATION likewise stops the motors."""

# Severity order: a failsafe never replaces an action further down this list with one above it
ACTION_RANK: dict[str, int] = {"none": 0, "warn": 1, "hold": 2, "return": 3, "land": 4, "disarm": 5}

DLL_ACTIONS: dict[int, Action] = {
    DLL_DISABLED: "none",
    DLL_HOLD: "hold",
    DLL_RETURN: "return",
    DLL_LAND: "land",
    DLL_TERMINATE: "disarm",
    DLL_DISARM: "disarm",
}
RCL_ACTIONS: dict[int, Action] = {
    RCL_DISABLED: "none",
    RCL_HOLD: "hold",
    RCL_RETURN: "return",
    RCL_LAND: "land",
    RCL_TERMINATE: "disarm",
    RCL_DISARM: "disarm",
}
OBL_ACTIONS: dict[int, Action] = {
    OBL_RETURN: "return",
    OBL_LAND: "land",
    OBL_HOLD: "hold",
    OBL_TERMINATE: "disarm",
    OBL_DISARM: "disarm",
}
"""COM_OBL_RC_ACT values that are not stick modes (those need live sticks: commander)."""


class BatteryLevel(IntEnum):
    """battery_status_s::BATTERY_WARNING_* (also MAV_BATTERY_CHARGE_STATE 1..4 minus one)."""

    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3


BATTERY_RECOVERY_MARGIN: Final = 0.02
"""The level eases only once the charge is this far above its threshold: a noisy battery
model must not announce "low" at every sample. PX4 filters the charge estimate instead."""


def battery_level(
    remaining: float, low: float, critical: float, emergency: float, previous: BatteryLevel
) -> BatteryLevel:
    """Warning level of a charge fraction: worse at once, better only with a margin."""
    if remaining < emergency:
        new = BatteryLevel.EMERGENCY
    elif remaining < critical:
        new = BatteryLevel.CRITICAL
    elif remaining < low:
        new = BatteryLevel.LOW
    else:
        new = BatteryLevel.NONE
    if new >= previous:
        return new
    thresholds = (math.inf, low, critical, emergency)
    # easing: the charge must clear the threshold of every level it leaves by the margin
    while previous > new and remaining >= thresholds[previous] + BATTERY_RECOVERY_MARGIN:
        previous = BatteryLevel(previous - 1)
    return previous


def battery_action(com_low_bat_act: int, level: BatteryLevel) -> Action:
    """PX4 ``fromBatteryWarningActParam``: low only warns; critical/emergency per parameter.

    COM_LOW_BAT_ACT: 0 warning, 1 Return (older PX4; kept: Return at both levels), 2 Land,
    3 Return at critical, Land at emergency.
    """
    if level <= BatteryLevel.LOW:
        return "warn" if level == BatteryLevel.LOW else "none"
    if com_low_bat_act == LOW_BAT_RETURN:
        return "return"
    if com_low_bat_act == LOW_BAT_LAND:
        return "land"
    if com_low_bat_act == LOW_BAT_RETURN_OR_LAND:
        return "return" if level == BatteryLevel.CRITICAL else "land"
    return "warn"


class LinkMonitor:
    """GCS heartbeat freshness, judged on the wall clock *and* the sim clock.

    Heartbeats arrive on the wall clock, so at ``--speedup 100`` ten seconds of sim time pass
    between two of them: the wall clock must say lost. When the sim runs slower than real
    time or the process stalls, wall time races ahead of the heartbeats still queued: the sim
    clock must say lost too. The link is lost only when both have waited COM_DL_LOSS_T.
    Nothing is judged before the first GCS heartbeat (PX4 likewise).
    """

    __slots__ = ("_last_sim_us", "_last_wall_us", "lost")

    def __init__(self) -> None:
        self._last_wall_us = -1
        self._last_sim_us = -1
        self.lost = False

    @property
    def seen(self) -> bool:
        return self._last_wall_us >= 0

    def heartbeat(self, wall_us: int, sim_us: int) -> bool:
        """Record one GCS heartbeat; True when it ends a loss (announce "regained")."""
        if wall_us > self._last_wall_us:
            self._last_wall_us = wall_us
        self._last_sim_us = sim_us
        regained = self.lost
        self.lost = False
        return regained

    def check(self, wall_us: int, sim_us: int, timeout_s: float) -> bool:
        """True once, on the tick the link becomes lost."""
        if self.lost or self._last_wall_us < 0:
            return False
        t_us = timeout_s * 1e6
        if wall_us - self._last_wall_us > t_us and sim_us - self._last_sim_us > t_us:
            self.lost = True
            return True
        return False


POSITION_PROBATION_US: Final = 1_000_000
"""PX4 ``checkPosVelValidity``: a position that failed counts again only after passing
continuously for 1 s."""


class PositionMonitor:
    """Whether the global position is good enough to fly on: valid and eph below the limit.

    Judged on the estimate's own (sim) clock: accuracy has nothing to do with peers. The
    probation applies to a position that was lost; the first fix after start-up counts at
    once (hexsitl's ``--auto-start`` arms on it; PX4's boot takes longer than 1 s anyway).
    """

    __slots__ = ("_ever_good", "_fail_us", "good")

    def __init__(self) -> None:
        self.good = True  # until the first estimate says otherwise
        self._ever_good = False
        self._fail_us = 0

    def update(self, valid: bool, eph_m: float, max_eph_m: float, now_us: int) -> bool:
        """Advance with this tick's estimate; returns ``good``."""
        passing = valid and eph_m <= max_eph_m  # a NaN eph fails
        if not passing:
            self._fail_us = now_us
            self.good = False
        elif self.good:
            self._ever_good = True
        elif not self._ever_good or now_us - self._fail_us >= POSITION_PROBATION_US:
            self.good = self._ever_good = True
        return self.good


__all__ = [
    "ACTION_RANK",
    "BATTERY_RECOVERY_MARGIN",
    "DLL_ACTIONS",
    "OBL_ACTIONS",
    "POSITION_PROBATION_US",
    "RCL_ACTIONS",
    "Action",
    "BatteryLevel",
    "LinkMonitor",
    "PositionMonitor",
    "battery_action",
    "battery_level",
]

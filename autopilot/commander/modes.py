"""Mode-switch checks: why a mode cannot be entered now (PX4's mode requirements).

A refused switch is TEMPORARILY_REJECTED with this text; the switch itself (leaving the
old mode, entering the new one) is the commander's, the modes' flying is mode_tasks.py's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.estimate import Estimate

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander


def mode_refusal(c: Commander, mode: FlightMode, est: Estimate, now_us: int) -> str | None:
    """Why ``mode`` cannot be entered now, or None when it can."""
    label = mode.label
    if mode.needs_global_position and not c.failsafes.global_ok(est):
        return f"{label} mode denied: no global position"
    if mode in (FlightMode.RTL, FlightMode.LAND) and not c.armed:
        return f"{label} mode denied: vehicle not armed"
    if mode is FlightMode.RTL and not c.home.valid:
        return "Return mode denied: no home position"
    if mode is FlightMode.MISSION and c.mission.total == 0:
        return "Mission mode denied: no valid mission"
    if mode is FlightMode.FOLLOW_TARGET and (not c.armed or c.landed):
        return "Follow Target mode denied: vehicle not flying"
    params = c._params
    if mode is FlightMode.OFFBOARD and c.tasks.trajectory is None:
        if not c.offboard.fresh(c._peer_now(now_us), params.get("COM_OF_LOSS_T")):
            return "Offboard mode denied: no setpoints"
        if c.offboard.needs_position() and not est.local_position_valid:
            return "Offboard mode denied: no local position"
    if mode.is_manual:
        if not c.manual.fresh(c._peer_now(now_us), params.get("COM_RC_LOSS_T")):
            return f"{label} mode denied: no manual control"
        if mode is FlightMode.POSCTL and not est.local_position_valid:
            return "Position mode denied: no local position"
    return None

"""Pre-arm checks: why arming is refused now, in PX4's order and words.

A pure reading of the vehicle's state (sensors and estimate health, the mode's needs,
battery, ground-station link, mission, the links' inputs and the sticks); arming and
disarming themselves change the commander's state and live there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.commander.failsafe import BatteryLevel
from autopilot.commander.params import DLL_DISABLED
from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.estimate import Estimate

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander

EstimatorFault = Callable[[], "str | None"]
"""Why the estimator is not fit to arm on (its innovation and fault checks), or None."""


def no_estimator_fault() -> str | None:
    """An estimator with no checks of its own (e.g. flying on truth)."""
    return None


def arming_refusal(c: Commander, est: Estimate, now_us: int, mode: FlightMode) -> str | None:
    """Why arming into ``mode`` is refused now (the STATUSTEXT), or None when allowed."""
    params = c._params
    checks = (
        (est.gyro_healthy, "gyro sensor unhealthy"),
        (est.accel_healthy, "accelerometer sensor unhealthy"),
        (est.mag_healthy, "compass sensor unhealthy"),
        (est.baro_healthy, "barometer sensor unhealthy"),
        (est.attitude_valid, "attitude estimate invalid"),
    )
    for ok, why in checks:
        if not ok:
            return f"Arming denied: {why}"
    fault = c.estimator_fault()
    if fault is not None:  # PX4: "Preflight Fail: height estimate not stable" and the like
        return f"Arming denied: {fault}"
    needs_global = mode.needs_global_position or params.get_int("COM_ARM_WO_GPS") == 0
    if needs_global and not (est.global_position_valid and est.gps_healthy):
        return "Arming denied: no global position"
    if mode in (FlightMode.POSCTL, FlightMode.OFFBOARD) and not est.local_position_valid:
        return "Arming denied: no local position"
    if mode.prevents_arming:
        return f"Arming denied: {mode.label} mode prevents arming"
    if c.battery_level >= BatteryLevel.CRITICAL:
        return "Arming denied: low battery"
    if params.get_int("NAV_DLL_ACT") != DLL_DISABLED and not c.gcs_connected:
        return "Arming denied: no connection to the ground control station"
    if mode is FlightMode.MISSION:
        if c.mission.total == 0:
            return "Arming denied: no valid mission"
        max_d = params.get("MIS_DIST_1WP")
        wp = c.mission.first_waypoint_ned(c.home.for_arming(est))
        home = c.home.for_arming(est)
        if max_d > 0.0 and wp is not None:
            d = math.hypot(wp[0] - home[0], wp[1] - home[1])
            if d > max_d:
                return f"Arming denied: first waypoint too far away ({d:.0f} m)"
    if mode is FlightMode.OFFBOARD and not c.offboard.fresh(
        c._peer_now(now_us), params.get("COM_OF_LOSS_T")
    ):
        return "Arming denied: no offboard setpoints"
    if mode.is_manual:
        if not c.manual.fresh(c._peer_now(now_us), params.get("COM_RC_LOSS_T")):
            return "Arming denied: manual control lost"
        thr = c.manual.sticks.throttle
        if mode in (FlightMode.POSCTL, FlightMode.ALTCTL) and thr > 0.6:
            return "Arming denied: throttle above center"
        if mode not in (FlightMode.POSCTL, FlightMode.ALTCTL) and thr > 0.2:
            return "Arming denied: high throttle"
    return None

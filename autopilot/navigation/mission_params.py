"""Parameters of the mission executor and auto modes (PX4 names and meanings)."""

from __future__ import annotations

from autopilot.params.registry import ParamDef

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "m",
             "Takeoff height above home when the command or mission gives none"),
    ParamDef("NAV_ACC_RAD", 2.0, 0.05, 200.0, "m",
             "Horizontal acceptance radius of a waypoint whose own radius is 0"),
    ParamDef("NAV_MC_ALT_RAD", 0.8, 0.05, 200.0, "m",
             "Vertical acceptance of waypoints and takeoff altitude"),
    ParamDef("MPC_ACC_HOR", 3.0, 2.0, 15.0, "m/s^2",
             "Horizontal acceleration of auto trajectories (missions, goto, return)"),
    ParamDef("MIS_DIST_1WP", 900.0, -1.0, 10000.0, "m",
             "Mission start refused if the first waypoint is farther from home (-1: off)"),
)  # fmt: skip

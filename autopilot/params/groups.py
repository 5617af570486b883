"""Where the registry finds each module's ``PARAMS``; add a module here to register it."""

from __future__ import annotations

import importlib

from autopilot.params.registry import ParamDef

# Modules that own parameters. Each exposes ``PARAMS: tuple[ParamDef, ...]``.
PARAM_MODULES: tuple[str, ...] = (
    "autopilot.control.gains",
    "autopilot.control.airframe_params",
    "autopilot.control.hover_thrust_estimator",
    "autopilot.commander.params",
    "autopilot.navigation.mission_params",
    "autopilot.params.system",
    "autopilot.estimation.ekf_params",
    "autopilot.estimation.battery",
    "autopilot.commander.motor_failure_detector",
    "autopilot.navigation.geofence",
    "autopilot.navigation.fence_check",
    "autopilot.navigation.planner_params",
    "autopilot.payload.fire_tracking",
    "autopilot.mavlink.signing",
)


def collect() -> list[ParamDef]:
    defs: list[ParamDef] = []
    for mod_name in PARAM_MODULES:
        mod = importlib.import_module(mod_name)
        defs.extend(mod.PARAMS)
    return defs

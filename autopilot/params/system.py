"""System-wide parameters: identity, failure injection gate, battery monitoring, estimator."""

from __future__ import annotations

from autopilot.params.registry import ParamDef

PARAMS: tuple[ParamDef, ...] = (
    ParamDef(
        "MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id (set by --instance at start-up)", True
    ),
    ParamDef("MAV_TYPE", 13, 0, 40, "", "MAV_TYPE in HEARTBEAT (13 = hexarotor)", True),
    ParamDef(
        "MAV_PROTO_VER", 2, 0, 2, "", "MAVLink 1 frames in: 2 dropped (v2 only), 0/1 executed", True
    ),
    ParamDef("SYS_FAILURE_EN", 0, 0, 1, "", "Enable MAV_CMD_INJECT_FAILURE (1 = allowed)", True),
    ParamDef("SYS_AUTOSTART", 6001, 0, 9_999_999, "", "Airframe id (6001 = generic hexa x)", True),
    ParamDef("BAT_LOW_THR", 0.15, 0.12, 0.5, "norm", "Low battery level (warning)"),
    ParamDef("BAT_CRIT_THR", 0.07, 0.05, 0.5, "norm", "Critical battery level"),
    ParamDef("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "norm", "Emergency battery level"),
    ParamDef("SYS_EST_TRUTH", 0, 0, 1, "", "1: fly on ground truth instead of the estimator", True),
)

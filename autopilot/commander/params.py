"""Parameters of the commander: arming, auto-disarm, failsafes, land detection, return mode.

PX4 names and meanings. The control cascade owns MPC_XY_CRUISE, MPC_TKO_SPEED,
MPC_LAND_SPEED, MPC_Z_VEL_MAX_* (autopilot/control/gains.py); the commander reads them.
"""

from __future__ import annotations

from typing import Final

from autopilot.params.registry import ParamDef

# COM_OBL_RC_ACT values (PX4 enumeration)
OBL_POSITION: Final = 0
OBL_ALTITUDE: Final = 1
OBL_MANUAL: Final = 2
OBL_RETURN: Final = 3
OBL_LAND: Final = 4
OBL_HOLD: Final = 5
OBL_TERMINATE: Final = 6
OBL_DISARM: Final = 7

# NAV_RCL_ACT values (PX4 enumeration)
RCL_DISABLED: Final = 0
RCL_HOLD: Final = 1
RCL_RETURN: Final = 2
RCL_LAND: Final = 3
RCL_TERMINATE: Final = 5
RCL_DISARM: Final = 6

# NAV_DLL_ACT values (PX4 enumeration; 4 was the Outback Challenge mode, gone from PX4)
DLL_DISABLED: Final = 0
DLL_HOLD: Final = 1
DLL_RETURN: Final = 2
DLL_LAND: Final = 3
DLL_TERMINATE: Final = 5
DLL_DISARM: Final = 6

# COM_LOW_BAT_ACT values (PX4 enumeration)
LOW_BAT_WARNING: Final = 0
LOW_BAT_RETURN: Final = 1
LOW_BAT_LAND: Final = 2
LOW_BAT_RETURN_OR_LAND: Final = 3

PARAMS: tuple[ParamDef, ...] = (
    # --- arming / disarming -------------------------------------------------------------
    ParamDef("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s",
             "Auto-disarm this long after landing (<= 0: never)"),
    ParamDef("COM_DISARM_PRFLT", 10.0, -1.0, 30.0, "s",
             "Auto-disarm if no takeoff this long after arming (<= 0: never)"),
    ParamDef("COM_ARM_WO_GPS", 1, 0, 1, "",
             "Arming without global position: 0 deny always, 1 allow in modes not needing it",
             True),
    # --- offboard and manual-control loss -----------------------------------------------
    ParamDef("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s",
             "Offboard setpoints older than this are lost (also the freshness to enter it)"),
    ParamDef("COM_OBL_RC_ACT", 0, 0, 7, "",
             "Offboard loss action: 0 Position, 1 Altitude, 2 Manual, 3 Return, 4 Land, "
             "5 Hold, 6 Terminate, 7 Disarm (stick modes need live sticks, else Hold)", True),
    ParamDef("COM_RC_LOSS_T", 0.5, 0.0, 35.0, "s",
             "MANUAL_CONTROL older than this is lost"),
    ParamDef("NAV_RCL_ACT", 2, 0, 6, "",
             "Manual-control loss action in stick modes: 0 none, 1 Hold, 2 Return, 3 Land, "
             "5 Terminate, 6 Disarm", True),
    # --- data-link loss and battery ------------------------------------------------------
    ParamDef("COM_DL_LOSS_T", 10.0, 5.0, 300.0, "s",
             "No GCS HEARTBEAT for this long (wall clock and sim clock) is a data-link loss"),
    ParamDef("NAV_DLL_ACT", 0, 0, 6, "",
             "Data-link loss action when armed, once a GCS was seen: 0 none, 1 Hold, 2 Return, "
             "3 Land, 5 Terminate, 6 Disarm (PX4 SITL's x500 airframe sets 2)", True),
    ParamDef("COM_LOW_BAT_ACT", 0, 0, 3, "",
             "Battery failsafe: 0 warn only, 1 Return, 2 Land at critical, 3 Return at "
             "critical and Land at emergency (levels: BAT_*_THR)", True),
    # --- land detector ------------------------------------------------------------------
    ParamDef("LNDMC_Z_VEL_MAX", 0.25, 0.1, 1.0, "m/s",
             "Landed only while the climb rate stays below this"),
    ParamDef("LNDMC_XY_VEL_MAX", 1.5, 0.2, 5.0, "m/s",
             "Landed only while the horizontal speed stays below this"),
    ParamDef("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, "s",
             "How long the ground-contact conditions must hold before landed"),
    # --- landing ------------------------------------------------------------------------
    ParamDef("MPC_LAND_ALT1", 10.0, 0.0, 122.0, "m",
             "Above this height auto descent is at MPC_Z_VEL_MAX_DN"),
    ParamDef("MPC_LAND_ALT2", 5.0, 0.0, 122.0, "m",
             "Below this height auto descent is at MPC_LAND_SPEED (linear in between)"),
    # --- return mode --------------------------------------------------------------------
    ParamDef("RTL_RETURN_ALT", 60.0, 0.0, 150.0, "m",
             "Return altitude above home: climb to it first unless already higher"),
    ParamDef("RTL_DESCEND_ALT", 30.0, 2.0, 100.0, "m",
             "After returning, descend to this height above home and loiter before landing"),
    ParamDef("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s",
             "Loiter time at RTL_DESCEND_ALT before landing (-1: loiter, never land)"),
    ParamDef("RTL_MIN_DIST", 10.0, 0.5, 100.0, "m",
             "Closer to home than this, return at max(current, RTL_DESCEND_ALT)"),
    # --- orbit (DO_ORBIT) ----------------------------------------------------------------
    ParamDef("MC_ORBIT_RAD_MAX", 1000.0, 1.0, 10000.0, "m",
             "Maximum radius of orbit: a DO_ORBIT outside 1 m..this is DENIED"),
    # --- stick mapping (POSCTL, ALTCTL, STABILIZED) -------------------------------------
    ParamDef("MPC_VEL_MANUAL", 10.0, 3.0, 20.0, "m/s",
             "Horizontal speed at full stick in Position mode"),
    ParamDef("MPC_MAN_TILT_MAX", 35.0, 1.0, 90.0, "deg",
             "Tilt at full stick in Stabilized mode"),
    ParamDef("MPC_MAN_Y_MAX", 150.0, 0.0, 400.0, "deg/s", "Yaw rate at full stick"),
)  # fmt: skip

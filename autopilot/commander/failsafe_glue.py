"""Failsafes glue: the triggers the commander watches and the mode switches they cause.

Each failsafe is a trigger (an edge: it fires once when its condition appears) and an
action from its parameter's table (commander/failsafe.py). The action switches the mode,
announced by a STATUSTEXT; the user may switch away afterwards and the failsafe does not
fire again until its condition clears and comes back (or, for the battery, worsens).
Actions degrade as PX4's: Hold or Return without a global position land; Land without
a local position descends (still AUTO.LAND, as PX4 reports Descend).

The triggers' state (data link, position quality, battery level) is this module's own;
the switch itself is the commander's (``Commander._switch``), as it is for a command.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Final, Literal

from autopilot.commander.failsafe import (
    ACTION_RANK,
    DLL_ACTIONS,
    OBL_ACTIONS,
    RCL_ACTIONS,
    Action,
    BatteryLevel,
    LinkMonitor,
    PositionMonitor,
    battery_action,
    battery_level,
)
from autopilot.commander.params import OBL_ALTITUDE, OBL_MANUAL, OBL_POSITION
from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.commander_events import (
    SEV_CRITICAL,
    SEV_EMERGENCY,
    SEV_INFO,
    SEV_WARNING,
    StatusText,
)
from autopilot.msg.estimate import Estimate
from autopilot.navigation.geofence import GeofenceBreach
from autopilot.params.registry import ParamStore

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander

NAN: Final = math.nan
DEFAULT_POS_FS_EPH_M: Final = 5.0  # PX4's COM_POS_FS_EPH default, when no module declares it

# what the battery levels say (PX4's commander_failsafe_enter_*_bat events) and how loud
BATTERY_TEXTS: dict[BatteryLevel, tuple[int, str]] = {
    BatteryLevel.LOW: (SEV_WARNING, "Low battery level, return advised"),
    BatteryLevel.CRITICAL: (SEV_CRITICAL, "Critical battery level, land now"),
    BatteryLevel.EMERGENCY: (SEV_EMERGENCY, "Emergency battery level, land immediately"),
}
BATTERY_CAUSES = {BatteryLevel.CRITICAL: "critical battery", BatteryLevel.EMERGENCY:
                  "emergency battery"}  # fmt: skip
FALLBACK_VERBS = {"return": "returning", "hold": "holding position", "land": "landing"}


def _finite(v: float) -> bool:
    return math.isfinite(v)


class Failsafes:
    """Battery, data link, offboard/manual link, position and geofence failsafes."""

    def __init__(self, commander: Commander, params: ParamStore) -> None:
        self._c = commander
        self._params = params
        self.link = LinkMonitor()
        self.position = PositionMonitor()
        self.position_failsafe = False  # a position-loss failsafe fired and was announced
        self.battery_remaining = NAN  # 0..1 as the battery model last said
        self.battery_voltage_v = NAN
        self.battery_level = BatteryLevel.NONE
        self.battery_announced = BatteryLevel.NONE
        self.battery_at_arming = BatteryLevel.NONE
        # COM_POS_FS_EPH is declared by the EKF's module (estimation/ekf_params.py) when that
        # is registered; read by name, PX4's default otherwise
        self.max_eph_m = (
            params.get("COM_POS_FS_EPH") if "COM_POS_FS_EPH" in params else DEFAULT_POS_FS_EPH_M
        )
        params.on_change(self._on_param_change)

    def _on_param_change(self, name: str, value: float) -> None:
        if name == "COM_POS_FS_EPH":
            self.max_eph_m = value

    def on_arm(self) -> None:
        """PX4: a battery level already reached at arming only warns (announced on the
        next tick); a position failsafe of the last flight is forgotten."""
        self.battery_at_arming = self.battery_level
        self.battery_announced = BatteryLevel.NONE
        self.position_failsafe = False

    # ---- inputs ---------------------------------------------------------------------------

    def on_battery(self, remaining_frac: float, voltage_v: float) -> None:
        """See :meth:`Commander.on_battery`."""
        if not (_finite(remaining_frac) and 0.0 <= remaining_frac <= 1.0):
            return
        self.battery_remaining = remaining_frac
        if _finite(voltage_v):
            self.battery_voltage_v = voltage_v
        g = self._params.get
        self.battery_level = battery_level(
            remaining_frac, g("BAT_LOW_THR"), g("BAT_CRIT_THR"), g("BAT_EMERGEN_THR"),
            self.battery_level,
        )  # fmt: skip

    @property
    def gcs_connected(self) -> bool:
        return self.link.seen and not self.link.lost

    def global_ok(self, est: Estimate) -> bool:
        return est.global_position_valid and self.position.good

    # ---- actions --------------------------------------------------------------------------

    def fallback(
        self, action: Action, est: Estimate, now_us: int, why: str, severity: int = SEV_CRITICAL
    ) -> None:
        """Switch for a failsafe: 'hold', 'return', 'land', 'disarm' (degrading as PX4)."""
        c = self._c
        if action == "disarm":
            c._outbox.append(StatusText(SEV_CRITICAL, f"{why}, disarming"))
            c._disarm("failsafe")
            return
        if action in ("none", "warn"):
            return
        global_ok = self.global_ok(est)
        if action == "return" and global_ok and c.home.valid:
            mode = FlightMode.RTL
        elif action in ("hold", "return") and global_ok:
            mode, action = FlightMode.LOITER, "hold"
        else:
            mode, action = FlightMode.LAND, "land"
        verb = FALLBACK_VERBS[action]
        if mode is FlightMode.LAND and not est.local_position_valid:
            verb = "descending"
        c._switch(mode, est, now_us, f"{why}, {verb}", severity)

    def failsafe(self, action: Action, est: Estimate, now_us: int, why: str) -> None:
        """A triggered failsafe in flight: act unless the vehicle already does as much.

        PX4's UX rule: already landing, a Return or Hold failsafe only warns; already
        returning, a Return failsafe does not restart the return.
        """
        if action in ("none", "warn"):
            return
        mode = self._c.mode
        busy = (mode is FlightMode.LAND and ACTION_RANK[action] <= ACTION_RANK["land"]) or (
            mode is FlightMode.RTL and action == "return"
        )
        if busy:
            self._c._outbox.append(StatusText(SEV_CRITICAL, f"{why}, continuing {mode.label}"))
            return
        self.fallback(action, est, now_us, why)

    # ---- triggers -------------------------------------------------------------------------

    def _offboard_loss_action(self, now_us: int) -> Action | Literal["sticks"]:
        c = self._c
        act = self._params.get_int("COM_OBL_RC_ACT")
        sticks = c.manual.fresh(c._peer_now(now_us), self._params.get("COM_RC_LOSS_T"))
        if act in (OBL_POSITION, OBL_ALTITUDE, OBL_MANUAL):
            return "sticks" if sticks else "hold"
        return OBL_ACTIONS.get(act, "hold")

    def _check_offboard_loss(self, est: Estimate, now_us: int) -> None:
        c = self._c
        p = self._params
        action = self._offboard_loss_action(now_us)
        if action == "sticks":
            target = {
                OBL_POSITION: FlightMode.POSCTL,
                OBL_ALTITUDE: FlightMode.ALTCTL,
            }.get(p.get_int("COM_OBL_RC_ACT"), FlightMode.STABILIZED)
            if target is FlightMode.POSCTL and not est.local_position_valid:
                target = FlightMode.ALTCTL
            why = f"Failsafe: offboard lost, switching to {target.label}"
            c._switch(target, est, now_us, why, SEV_CRITICAL)
        elif c.armed and not c.landed:
            self.fallback(action, est, now_us, "Failsafe: offboard lost")
        else:
            c._switch(FlightMode.LOITER, est, now_us, "Failsafe: offboard lost, holding")

    def _check_battery(self, est: Estimate, now_us: int) -> None:
        """Announce a new battery level; at critical/emergency act per COM_LOW_BAT_ACT."""
        c = self._c
        level = self.battery_level
        announced = self.battery_announced
        self.battery_announced = level
        if level < announced:
            if level == BatteryLevel.NONE:
                c._outbox.append(StatusText(SEV_INFO, "Battery level recovered"))
            return
        severity, text = BATTERY_TEXTS[level]
        c._outbox.append(StatusText(severity, text))
        if level <= self.battery_at_arming or c.landed:
            return  # PX4: only a level worse than at arming triggers the action
        action = battery_action(self._params.get_int("COM_LOW_BAT_ACT"), level)
        self.failsafe(action, est, now_us, f"Failsafe: {BATTERY_CAUSES.get(level, 'battery')}")

    def _on_link_lost(self, est: Estimate, now_us: int) -> None:
        c = self._c
        c._outbox.append(StatusText(SEV_WARNING, "Connection to ground station lost"))
        action = DLL_ACTIONS.get(self._params.get_int("NAV_DLL_ACT"), "none")
        # PX4 ignores the loss when disarmed and while landing (dll_loss_ignored_land)
        if not c.armed or c.landed or c.mode is FlightMode.LAND:
            return
        self.failsafe(action, est, now_us, "Failsafe: data link lost")

    def _check_position(self, est: Estimate, now_us: int, global_ok: bool) -> None:
        """A mode that cannot fly without the position it has lost falls back (PX4's mode
        fallback): Position -> Altitude; the auto modes -> Land (descending without a local
        position); offboard position setpoints -> Land. When the position returns the
        failsafe mode stays until the user switches (announced)."""
        c = self._c
        mode = c.mode
        local_ok = est.local_position_valid
        if mode.needs_global_position and not global_ok:
            why = "Failsafe: no global position" if local_ok else "Failsafe: no position"
            self.position_failsafe = True
            self.fallback("land", est, now_us, why)
        elif mode is FlightMode.POSCTL and not local_ok:
            self.position_failsafe = True
            c._switch(
                FlightMode.ALTCTL, est, now_us,
                "Failsafe: no local position, switching to Altitude", SEV_CRITICAL,
            )  # fmt: skip
        elif mode is FlightMode.OFFBOARD and not local_ok and c.offboard.needs_position():
            self.position_failsafe = True
            self.fallback("land", est, now_us, "Failsafe: no local position")
        elif self.position_failsafe and global_ok and local_ok:
            self.position_failsafe = False
            c._outbox.append(
                StatusText(SEV_INFO, f"Global position regained, staying in {mode.label}")
            )

    def check(self, est: Estimate, now_us: int) -> None:
        """One tick of every trigger, in PX4's order of precedence."""
        c = self._c
        p = self._params
        global_ok = self.position.update(
            est.global_position_valid, est.eph_m, self.max_eph_m, now_us
        )
        global_ok = global_ok and est.global_position_valid
        if self.battery_level != self.battery_announced and c.armed:
            self._check_battery(est, now_us)
        link = self.link
        if (
            link.seen
            and not link.lost
            and link.check(c._peer_now(now_us), now_us, p.get("COM_DL_LOSS_T"))
        ):
            self._on_link_lost(est, now_us)
        mode = c.mode
        if (
            mode is FlightMode.OFFBOARD
            and c.tasks.trajectory is None
            and not c.offboard.fresh(c._peer_now(now_us), p.get("COM_OF_LOSS_T"))
        ):
            self._check_offboard_loss(est, now_us)
            return
        if not c.armed or c.landed:
            return
        if mode.is_manual and not c.manual.fresh(c._peer_now(now_us), p.get("COM_RC_LOSS_T")):
            action = RCL_ACTIONS.get(p.get_int("NAV_RCL_ACT"), "hold")
            if action != "none":
                self.fallback(action, est, now_us, "Failsafe: manual control lost")
            return
        self._check_position(est, now_us, global_ok)

    def on_geofence_breach(self, breach: GeofenceBreach, est: Estimate, now_us: int) -> None:
        """See :meth:`Commander.on_geofence_breach`."""
        if breach.action == "none":
            return
        c = self._c
        if breach.action == "warn":
            c._outbox.append(StatusText(SEV_CRITICAL, breach.cause))
            return
        self.failsafe(breach.action, est, now_us, breach.cause)
        if c.mode is FlightMode.LOITER:
            c.tasks.hold_pos = breach.hold_ned_m
            c.tasks.clear_hold_legs()

"""The commander: arming, flight modes, commands, failsafes and land detection, as PX4's.

Called at 50 Hz with the estimate; answers MAV_CMD requests with a :class:`CommandOutcome`
and produces the :class:`Setpoint` the control cascade flies. Mode semantics, command
results and texts follow PX4 (``src/modules/commander``, ``navigator``, flight tasks):
a mode change that cannot happen now is TEMPORARILY_REJECTED with a STATUSTEXT saying why,
arming refusals likewise; parameters that make no sense are DENIED; unknown commands are
UNSUPPORTED. Duplicates (MAVSDK resends) are idempotent: re-requesting the active mode does
not restart it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, Protocol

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
from autopilot.commander.land_detector import LOW_THRUST_FRACTION, LandDetector
from autopilot.commander.manual import ManualInput, Sticks, StickTask
from autopilot.commander.params import (
    DLL_DISABLED,
    OBL_ALTITUDE,
    OBL_MANUAL,
    OBL_POSITION,
)
from autopilot.commander.px4_modes import (
    FlightMode,
    base_mode,
    mode_from_base_mode,
    mode_from_main_sub,
)
from autopilot.lib.geodesy import GeoOrigin
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    SEV_CRITICAL,
    SEV_EMERGENCY,
    SEV_INFO,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
    CommandOutcome,
    ItemReached,
    Outbound,
    StatusText,
)
from autopilot.msg.estimate import Estimate
from autopilot.msg.mission_item import MissionItem
from autopilot.msg.setpoint import IDLE, ControlMode, Setpoint
from autopilot.navigation.flight_tasks import (
    LandDescent,
    LegTracker,
    MotionLimits,
    OrbitTask,
    OrbitYaw,
    ReturnPhase,
    ReturnTask,
    hold_setpoint,
    stopping_point,
    yaw_towards,
)
from autopilot.navigation.geofence import GeofenceBreach
from autopilot.navigation.mission_executor import ACTIVE, FlightPhase, MissionExecutor
from autopilot.navigation.offboard import OffboardInput
from autopilot.params.registry import ParamStore
from autopilot.payload.fire_tracking import (
    DetectionSource,
    FollowConfig,
    FollowTargetTask,
    GcsTarget,
    GimbalPort,
    gimbal_command_params,
    target_from_follow_target,
)

Vec3 = tuple[float, float, float]
NAN = math.nan

# MAV_CMD handled here
CMD_NAV_WAYPOINT = 16
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_ORBIT = 34
CMD_DO_SET_MODE = 176
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_FLIGHTTERMINATION = 185
CMD_DO_REPOSITION = 192
CMD_DO_PAUSE_CONTINUE = 193
CMD_PREFLIGHT_REBOOT_SHUTDOWN = 246
CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
# camera and gimbal commands the commander accepts and counts when it is used alone; the
# vehicle hands the ones its payload flies (autopilot/payload/payload.py) to the payload first
PAYLOAD_COMMANDS = frozenset({203, 206, 530, 1000, 1001, 2000, 2001, 2500, 2501})

FORCE_MAGIC = 21196  # ARM_DISARM param2: arm without checks / disarm in the air (kill)
INT32_MAX_F = 2147483647.0  # COMMAND_INT x/y "use current position"

# MAV_STATE, MAV_LANDED_STATE
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
LANDED_ON_GROUND = 1
LANDED_IN_AIR = 2
LANDED_TAKEOFF = 3
LANDED_LANDING = 4

RELATIVE_FRAMES = frozenset({3, 6, 10, 11})
ORBIT_DEFAULT_RADIUS_M = 10.0
ORBIT_DEFAULT_SPEED_M_S = 1.0  # PX4 FlightTaskOrbit's default tangential speed
DT_MAX_S = 0.2
DEFAULT_POS_FS_EPH_M = 5.0  # PX4's COM_POS_FS_EPH default, when no module declares it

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


class TrajectoryReference(Protocol):
    """A time-parameterised reference (navigation.trajectory): NED metres about its origin."""

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: float) -> tuple[Vec3, Vec3, Vec3]: ...


class _OnboardTrajectory:
    """A trajectory being flown: sim time -> position setpoint with v and a feedforward.

    The acceleration is taken ``lead_s`` ahead of the position and velocity: a thrust
    vector commanded now is realised one attitude lag later (position_control.
    attitude_lag_s), so the feedforward asks now for what the reference needs then (a
    jerk feedforward, a(t + τ) ≈ a(t) + τ j(t), without differentiating). The position
    and velocity are the reference's at t: the lead moves no setpoint, the tracking error
    stays truth - p(t)."""

    __slots__ = ("_end", "_lead_s", "_origin", "_start_us", "_traj", "_yaw")

    def __init__(
        self,
        traj: TrajectoryReference,
        start_us: int,
        origin: Vec3,
        yaw_rad: float,
        lead_s: float = 0.0,
    ) -> None:
        self._traj = traj
        self._start_us = start_us
        self._origin = origin
        self._yaw = yaw_rad
        self._lead_s = lead_s
        self._end = traj.duration_s

    def setpoint(self, now_us: int) -> Setpoint:
        t = (now_us - self._start_us) * 1e-6
        end = self._end
        tc = min(max(t, 0.0), end)
        p, v, a = self._traj.sample(tc)
        if t > end:
            v = a = (0.0, 0.0, 0.0)
        elif self._lead_s > 0.0:
            # not past the end: the reference stops there (its last point is held)
            a = self._traj.sample(min(tc + self._lead_s, end))[2]
        o = self._origin
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(o[0] + p[0], o[1] + p[1], o[2] + p[2]),
            vel_ned_m_s=v,
            acc_ned_m_s2=a,
            yaw_rad=self._yaw,
        )


class Commander:
    """Vehicle state machine; everything the telemetry reports is a plain attribute."""

    def __init__(self, params: ParamStore, origin: GeoOrigin) -> None:
        self._params = params
        self._origin = origin
        self.mission = MissionExecutor(params, origin)
        self.offboard = OffboardInput(origin)
        self.manual = ManualInput()
        self.land_detector = LandDetector(params)
        self.armed = False
        self.mode = FlightMode.LOITER  # PX4 SITL without RC shows Hold after boot
        self.setpoint: Setpoint = IDLE
        self.reboot_requested = False
        self.payload_commands = 0
        self.home_valid = False
        self.home_ned_m: Vec3 = (0.0, 0.0, 0.0)
        self.home_yaw_rad = 0.0
        self._outbox: list[Outbound] = []
        self._peer_us: int | None = None
        # failsafe inputs and their state (see _check_failsafes)
        self._link = LinkMonitor()
        self._position = PositionMonitor()
        self._position_failsafe = False  # a position-loss failsafe fired and was announced
        self.battery_remaining = NAN  # 0..1 as the battery model last said
        self.battery_voltage_v = NAN
        self.battery_level = BatteryLevel.NONE
        self._battery_announced = BatteryLevel.NONE
        self._battery_at_arming = BatteryLevel.NONE
        # COM_POS_FS_EPH is declared by the EKF's module (estimation/ekf_params.py) when that
        # is registered; read by name, PX4's default otherwise
        self._max_eph_m = (
            params.get("COM_POS_FS_EPH") if "COM_POS_FS_EPH" in params else DEFAULT_POS_FS_EPH_M
        )
        params.on_change(self._on_param_change)
        self._est: Estimate | None = None
        self._last_us = -1
        self._landed_since_us = 0
        self._taken_off = False
        self._speed_override_m_s = NAN
        # per-mode state
        self._hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self._yaw = 0.0
        self._goto: list[LegTracker] = []
        self._goto_targets: list[Vec3] = []
        self._goto_speed_m_s = NAN
        self._goto_speed_limits = MotionLimits.from_params(params)
        self._takeoff_yaw = NAN
        self._takeoff_leg: LegTracker | None = None
        self._takeoff_z = NAN
        self._land: LandDescent | None = None
        self._rtl: ReturnTask | None = None
        self._orbit: OrbitTask | None = None
        self._stick: StickTask | None = None
        self._trajectory: _OnboardTrajectory | None = None
        self._follow: FollowTargetTask | None = None
        self._follow_target: GcsTarget | None = None
        self._fire_detections: DetectionSource | None = None
        self._gimbal: GimbalPort | None = None
        self._commands: dict[int, Callable[[CommandRequest, Estimate, int], CommandOutcome]] = {
            CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            CMD_NAV_TAKEOFF: self._cmd_takeoff,
            CMD_NAV_LAND: self._cmd_land,
            CMD_NAV_RETURN_TO_LAUNCH: self._cmd_rtl,
            CMD_DO_SET_MODE: self._cmd_set_mode,
            CMD_DO_REPOSITION: self._cmd_reposition,
            CMD_DO_ORBIT: self._cmd_orbit,
            CMD_DO_SET_HOME: self._cmd_set_home,
            CMD_DO_CHANGE_SPEED: self._cmd_change_speed,
            CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._cmd_reboot,
            CMD_MISSION_START: self._cmd_mission_start,
            CMD_DO_PAUSE_CONTINUE: self._cmd_pause_continue,
            CMD_DO_FLIGHTTERMINATION: self._cmd_flight_termination,
        }

    def _on_param_change(self, name: str, value: float) -> None:
        if name == "COM_POS_FS_EPH":
            self._max_eph_m = value

    # ---- read-only state for telemetry ----------------------------------------------------

    @property
    def main_mode(self) -> int:
        return self.mode.main

    @property
    def sub_mode(self) -> int:
        return self.mode.sub

    @property
    def custom_mode(self) -> int:
        return self.mode.custom_mode

    @property
    def base_mode(self) -> int:
        return base_mode(self.mode, self.armed)

    @property
    def system_status(self) -> int:
        return MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY

    @property
    def landed(self) -> bool:
        return self.land_detector.landed

    @property
    def landed_state(self) -> int:
        if not self.armed or self.land_detector.landed:
            return LANDED_ON_GROUND
        mode = self.mode
        if mode is FlightMode.TAKEOFF:
            return LANDED_TAKEOFF
        if mode is FlightMode.LAND:
            return LANDED_LANDING
        if mode is FlightMode.RTL and self._rtl is not None and self._rtl.phase is ReturnPhase.LAND:
            return LANDED_LANDING
        if mode is FlightMode.MISSION:
            phase = self.mission.phase
            if phase is FlightPhase.TAKEOFF:
                return LANDED_TAKEOFF
            if phase is FlightPhase.LANDING:
                return LANDED_LANDING
        return LANDED_IN_AIR

    @property
    def home_lat_deg(self) -> float:
        return self._origin.to_geodetic(*self.home_ned_m)[0]

    @property
    def home_lon_deg(self) -> float:
        return self._origin.to_geodetic(*self.home_ned_m)[1]

    @property
    def home_alt_m(self) -> float:
        return self._origin.to_geodetic(*self.home_ned_m)[2]

    @property
    def mission_seq_current(self) -> int:
        return self.mission.shown_seq

    @property
    def mission_total(self) -> int:
        return self.mission.total

    @property
    def mission_state(self) -> int:
        return self.mission.state

    @property
    def mission_id(self) -> int:
        return self.mission.mission_id

    def target_global(self) -> tuple[float, float, float] | None:
        """The position setpoint as (lat deg, lon deg, alt AMSL m), None when not commanded."""
        p = self.setpoint.pos_ned_m
        if self.setpoint.mode is not ControlMode.POSITION or not all(_finite(v) for v in p):
            return None
        return self._origin.to_geodetic(*p)

    def drain_outbox(self) -> list[Outbound]:
        out = self._outbox
        out.extend(self.mission.drain())
        self._outbox = []
        return out

    # ---- mission plan ---------------------------------------------------------------------

    def on_mission_stored(
        self, items: tuple[MissionItem, ...], uploaded: tuple[MissionItem, ...] | None = None
    ) -> None:
        """A new plan. Flying a mission, PX4 continues with the new plan from its start.
        ``uploaded``: the plan as sent when ``items`` is it rerouted (MissionExecutor)."""
        flying = self.mode is FlightMode.MISSION and self.mission.state == ACTIVE
        self.mission.set_plan(items, uploaded)
        if flying and self._est is not None:
            self._activate_mission_or_hold(self._est, self._last_us)

    def on_mission_cleared(self) -> None:
        flying = self.mode is FlightMode.MISSION and self.mission.state == ACTIVE
        self.mission.clear()
        if flying and self._est is not None:
            self._switch(FlightMode.LOITER, self._est, self._last_us, "Mission cleared, holding")

    def on_mission_set_current(self, seq: int) -> None:
        if not self.mission.set_current(seq):
            return
        if self.mode is FlightMode.MISSION and self.armed and self._est is not None:
            self._activate_mission_or_hold(self._est, self._last_us)

    def _activate_mission_or_hold(self, est: Estimate, now_us: int) -> None:
        refusal = self.mission.activate(est, now_us, self.home_ned_m, self.landed)
        if refusal is not None:
            self._switch(FlightMode.LOITER, est, now_us, refusal)

    # ---- vehicle messages -----------------------------------------------------------------

    def set_peer_time(self, wall_us: int) -> None:
        """Wall time for timeouts that wait on a ground station (offboard, manual sticks).

        Peers stream on the wall clock, so at a speed-up their setpoints arrive further
        apart in sim time; judging their freshness on the wall clock keeps `--speedup N`
        from tripping COM_OF_LOSS_T / COM_RC_LOSS_T. Without it (pure tests), sim time.
        """
        self._peer_us = wall_us

    def _peer_now(self, now_us: int) -> int:
        return now_us if self._peer_us is None else self._peer_us

    def on_gcs_heartbeat(self, peer_wall_us: int) -> None:
        """A HEARTBEAT from a ground station (MAV_TYPE_GCS) on any link, at wall time ``us``.

        Starts data-link-loss supervision (COM_DL_LOSS_T, NAV_DLL_ACT); after a loss it is
        announced as regained. The failsafe mode itself stays until the user changes mode,
        as PX4's (ClearCondition::OnModeChangeOrDisarm).
        """
        if self._peer_us is None or peer_wall_us > self._peer_us:
            self._peer_us = peer_wall_us
        if self._link.heartbeat(peer_wall_us, max(self._last_us, 0)):
            self._outbox.append(StatusText(SEV_INFO, "Data link regained"))

    @property
    def gcs_connected(self) -> bool:
        """A GCS heartbeat was seen and is not older than COM_DL_LOSS_T."""
        return self._link.seen and not self._link.lost

    def on_battery(self, remaining_frac: float, voltage_v: float, now_us: int) -> None:
        """The battery model's state of charge (0..1) and voltage, at 1-5 Hz.

        The warning level (BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR) is worked out here;
        the next :meth:`update` announces it and acts on it (COM_LOW_BAT_ACT). Values that
        are not finite (unknown charge) are ignored.
        """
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

    def on_vehicle_message(self, msg: object, est: Estimate, now_us: int) -> None:
        """Offboard setpoints and MANUAL_CONTROL; anything else is ignored."""
        get_type = getattr(msg, "get_type", None)
        kind = get_type() if callable(get_type) else None
        if kind == "MANUAL_CONTROL":
            self.manual.on_message(msg, self._peer_now(now_us))
        elif kind == "FOLLOW_TARGET":
            target = target_from_follow_target(msg, self._origin, self._peer_now(now_us))
            if target is not None:
                self._follow_target = target
        else:
            self.offboard.on_message(msg, est, self._peer_now(now_us), self.home_ned_m)

    # ---- commands -------------------------------------------------------------------------

    def handle_command(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        """Answer one COMMAND_LONG/COMMAND_INT; never raises on peer input."""
        self._est = est
        handler = self._commands.get(req.command)
        if handler is not None:
            return handler(req, est, now_us)
        if req.command in PAYLOAD_COMMANDS:
            self.payload_commands += 1
            return CommandOutcome(ACCEPTED)
        return CommandOutcome(UNSUPPORTED)

    @staticmethod
    def _reject(text: str, result: int = TEMPORARILY_REJECTED) -> CommandOutcome:
        return CommandOutcome(result, text, SEV_CRITICAL)

    def _cmd_arm_disarm(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        p1, p2 = req.params[0], req.params[1]
        action = round(p1) if _finite(p1) else -1
        if action not in (0, 1):
            return self._reject(f"Unsupported ARM_DISARM param: {p1:.3f}", DENIED)
        forced = _finite(p2) and round(p2) == FORCE_MAGIC
        if action == 1:
            if self.armed:
                return CommandOutcome(ACCEPTED)
            reason = None if forced else self.arming_refusal(est, now_us)
            if reason is not None:
                return self._reject(reason)
            self._arm(est, now_us)
            return CommandOutcome(ACCEPTED, "Armed by external command", SEV_INFO)
        if not self.armed:
            return CommandOutcome(ACCEPTED)
        if not forced and not self.landed:
            return self._reject("Disarming denied: not landed")
        self._disarm("kill-switch" if forced and not self.landed else "external command")
        return CommandOutcome(ACCEPTED)

    def _takeoff_target_z(self, req: CommandRequest) -> float:
        alt = req.params[6]
        if _finite(alt):
            if req.is_int and req.frame in RELATIVE_FRAMES:
                return self.home_ned_m[2] - alt
            return self._origin.alt_m - alt
        return self.home_ned_m[2] - self._params.get("MIS_TAKEOFF_ALT")

    def _cmd_takeoff(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self.armed:
            return self._reject("Takeoff denied: vehicle not armed")
        reason = self._mode_refusal(FlightMode.TAKEOFF, est, now_us)
        if reason is not None:
            return self._reject(reason)
        target_z = self._takeoff_target_z(req)
        yaw_deg = req.params[3]
        self._takeoff_yaw = math.radians(yaw_deg) if _finite(yaw_deg) else NAN
        if self.mode is FlightMode.TAKEOFF and abs(target_z - self._takeoff_z) < 1e-3:
            return CommandOutcome(ACCEPTED)  # a resend: keep climbing
        self._takeoff_z = target_z
        if self.mode is FlightMode.TAKEOFF:
            self._start_takeoff(est)
        else:
            self._switch(FlightMode.TAKEOFF, est, now_us)
        return CommandOutcome(ACCEPTED)

    def _cmd_land(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self.armed:
            return self._reject("Land denied: vehicle not armed")
        out = self._request_mode(FlightMode.LAND, est, now_us)
        if out.result == ACCEPTED:
            return CommandOutcome(ACCEPTED, "Landing at current position", SEV_INFO)
        return out

    def _cmd_rtl(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self.armed:
            return self._reject("Return denied: vehicle not armed")
        out = self._request_mode(FlightMode.RTL, est, now_us)
        if out.result == ACCEPTED:
            return CommandOutcome(ACCEPTED, "Returning to launch", SEV_INFO)
        return out

    def _cmd_set_mode(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        p1, p2, p3 = req.params[0], req.params[1], req.params[2]
        base = int(p1) if _finite(p1) and p1 >= 0 else 0
        if base & 1:  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            main = int(p2) if _finite(p2) else -1
            sub = int(p3) if _finite(p3) else 0
            mode = mode_from_main_sub(main, sub)
        else:
            mode = mode_from_base_mode(base)
        if mode is None:
            return self._reject("Unsupported mode", DENIED)
        if mode is FlightMode.ORBIT and self.mode is not FlightMode.ORBIT:
            return self._reject("Orbit mode needs DO_ORBIT")
        return self._request_mode(mode, est, now_us)

    def _command_position(
        self, req: CommandRequest, est: Estimate, *, honour_frame: bool = True
    ) -> Vec3:
        """Target of DO_REPOSITION / DO_ORBIT centre: x/y/z with "current" defaults.

        ``honour_frame=False`` reads z as AMSL whatever the frame, as PX4 does for every
        COMMAND_INT: MAVSDK's ``do_orbit`` sends an AMSL altitude in the frame it leaves at
        its default, GLOBAL_RELATIVE_ALT.
        """
        x, y, z = req.params[4], req.params[5], req.params[6]
        here = est.pos_ned_m
        if req.is_int:
            use_current = (
                not (_finite(x) and _finite(y))
                or (x == 0 and y == 0)
                or (x >= INT32_MAX_F or y >= INT32_MAX_F)
            )
            lat, lon = x * 1e-7, y * 1e-7
        else:
            use_current = not (_finite(x) and _finite(y))
            lat, lon = x, y
        if use_current:
            n, e = here[0], here[1]
        else:
            n, e, _ = self._origin.to_ned(lat, lon, self._origin.alt_m)
        if not _finite(z):
            d = here[2]
        elif honour_frame and req.is_int and req.frame in RELATIVE_FRAMES:
            d = self.home_ned_m[2] - z
        else:
            d = self._origin.alt_m - z
        return (n, e, d)

    def _cmd_reposition(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self.armed:
            return self._reject("Reposition denied: vehicle not armed")
        reason = self._mode_refusal(FlightMode.LOITER, est, now_us)
        if reason is not None:
            return self._reject(reason)
        target = self._command_position(req, est)
        lat_ok = -90.0 <= self._origin.to_geodetic(*target)[0] <= 90.0
        if not lat_ok:
            return self._reject("Reposition denied: invalid position", DENIED)
        speed = req.params[0]
        self._goto_speed_m_s = speed if _finite(speed) and speed > 0.0 else NAN
        yaw = req.params[3]
        if self.mode is not FlightMode.LOITER:
            self._switch(FlightMode.LOITER, est, now_us)
        self._start_goto(target, est, yaw if _finite(yaw) else NAN)
        return CommandOutcome(ACCEPTED)

    def _cmd_orbit(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self.armed or self.landed:
            return self._reject("Orbit denied: vehicle not flying")
        reason = self._mode_refusal(FlightMode.ORBIT, est, now_us)
        if reason is not None:
            return self._reject(reason)
        radius, speed, yaw_b = req.params[0], req.params[1], req.params[2]
        center = self._command_position(req, est, honour_frame=False)
        prev = self._orbit if self.mode is FlightMode.ORBIT else None
        x, y = req.params[4], req.params[5]
        keep_center = prev is not None and (
            not (_finite(x) and _finite(y)) or (req.is_int and x >= INT32_MAX_F)
        )
        if keep_center and prev is not None:
            center = (prev.center[0], prev.center[1], center[2])
        if not _finite(radius) or radius == 0.0:
            if prev is not None:
                radius = prev.radius_m
            else:
                here = est.pos_ned_m
                dist = math.hypot(here[0] - center[0], here[1] - center[1])
                radius = dist if dist >= 1.0 else ORBIT_DEFAULT_RADIUS_M
        if not _finite(speed) or speed == 0.0:
            speed = prev.speed_m_s if prev is not None else ORBIT_DEFAULT_SPEED_M_S
        try:
            yaw_mode = OrbitYaw(int(yaw_b)) if _finite(yaw_b) else OrbitYaw.FRONT_TO_CENTER
        except ValueError:
            yaw_mode = OrbitYaw.FRONT_TO_CENTER
        if speed < 0.0:  # a negative speed flies the other way round, as PX4
            radius, speed = -radius, -speed
        limits = self._limits(NAN)
        if (
            prev is not None
            and prev.center == (center[0], center[1])
            and prev.z_m == center[2]
            and abs(prev.radius_m - abs(radius)) < 1e-6
        ):
            prev.set_speed(speed)  # a resend or a speed change: keep circling smoothly
        else:
            self._orbit = OrbitTask(
                (center[0], center[1]), center[2], radius, speed, yaw_mode, limits, est
            )
        if self.mode is not FlightMode.ORBIT:
            self._switch(FlightMode.ORBIT, est, now_us)
        return CommandOutcome(ACCEPTED)

    def _cmd_set_home(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        p1 = req.params[0]
        if _finite(p1) and p1 > 0.5:
            if not est.global_position_valid:
                return self._reject("Set home denied: no global position")
            self._set_home(est.pos_ned_m, est.yaw_rad)
            return CommandOutcome(ACCEPTED)
        x, y, z = req.params[4], req.params[5], req.params[6]
        if not (_finite(x) and _finite(y) and _finite(z)):
            return self._reject("Set home denied: position missing", DENIED)
        lat, lon = (x * 1e-7, y * 1e-7) if req.is_int else (x, y)
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return self._reject("Set home denied: invalid position", DENIED)
        alt = z
        if req.is_int and req.frame in RELATIVE_FRAMES:
            alt = self.home_alt_m + z
        yaw_deg = req.params[3]
        yaw = math.radians(yaw_deg) if _finite(yaw_deg) else self.home_yaw_rad
        self._set_home(self._origin.to_ned(lat, lon, alt), yaw)
        return CommandOutcome(ACCEPTED)

    def _cmd_change_speed(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        speed = req.params[1]
        if not _finite(speed) or speed == -1.0:
            return CommandOutcome(ACCEPTED)  # no change
        if speed == -2.0:
            new = NAN
        elif 0.0 < speed <= 50.0:
            new = speed
        else:
            return self._reject(f"Speed change denied: {speed:g} m/s", DENIED)
        self._speed_override_m_s = new
        self.mission.speed_m_s = new
        if self.mode is FlightMode.LOITER and self._goto_targets:
            self._goto_speed_m_s = NAN
            self._start_goto(self._goto_targets[-1], est, self._yaw)
        return CommandOutcome(ACCEPTED)

    def _cmd_reboot(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        p1 = req.params[0]
        action = round(p1) if _finite(p1) else 0
        if action == 0:
            return CommandOutcome(ACCEPTED)
        if action not in (1, 2, 3):
            return CommandOutcome(DENIED)
        if self.armed:
            return self._reject("Reboot denied: vehicle armed", DENIED)
        self.reboot_requested = True
        return CommandOutcome(ACCEPTED)

    def _cmd_mission_start(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        total = self.mission.total
        if total == 0:
            return self._reject("Mission start denied: no valid mission", DENIED)
        first = req.params[0]
        if not (_finite(first) and -1.0 <= first < total):
            return self._reject(f"Mission start denied: item {first:g} not in plan", DENIED)
        if first >= 0:
            self.mission.set_current(int(first))
        if not self.armed:
            reason = self.arming_refusal(est, now_us, FlightMode.MISSION)
            if reason is not None:
                return self._reject(reason)
            self._switch(FlightMode.MISSION, est, now_us)
            self._arm(est, now_us)
            return CommandOutcome(ACCEPTED)
        return self._request_mode(FlightMode.MISSION, est, now_us, restart=first >= 0)

    def _cmd_pause_continue(
        self, req: CommandRequest, est: Estimate, now_us: int
    ) -> CommandOutcome:
        p1 = req.params[0]
        if _finite(p1) and round(p1) == 0:
            if not self.armed:
                return self._reject("Pause denied: vehicle not armed")
            return self._request_mode(FlightMode.LOITER, est, now_us)
        if _finite(p1) and round(p1) == 1:
            if not self.armed:
                return self._reject("Continue denied: vehicle not armed")
            return self._request_mode(FlightMode.MISSION, est, now_us)
        return self._reject(f"Unsupported PAUSE_CONTINUE param: {p1:g}", DENIED)

    def _cmd_flight_termination(
        self, req: CommandRequest, est: Estimate, now_us: int
    ) -> CommandOutcome:
        p1 = req.params[0]
        if not (_finite(p1) and p1 > 0.5) or not self.armed:
            return CommandOutcome(DENIED)
        self._disarm("flight termination")
        return CommandOutcome(ACCEPTED, "Flight termination: motors stopped", SEV_CRITICAL)

    # ---- arming ---------------------------------------------------------------------------

    def arming_refusal(
        self, est: Estimate, now_us: int, mode: FlightMode | None = None
    ) -> str | None:
        """Why arming is refused now (the STATUSTEXT), or None when it is allowed."""
        mode = self.mode if mode is None else mode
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
        needs_global = mode.needs_global_position or self._params.get_int("COM_ARM_WO_GPS") == 0
        if needs_global and not (est.global_position_valid and est.gps_healthy):
            return "Arming denied: no global position"
        if mode in (FlightMode.POSCTL, FlightMode.OFFBOARD) and not est.local_position_valid:
            return "Arming denied: no local position"
        if mode.prevents_arming:
            return f"Arming denied: {mode.label} mode prevents arming"
        if self.battery_level >= BatteryLevel.CRITICAL:
            return "Arming denied: low battery"
        if self._params.get_int("NAV_DLL_ACT") != DLL_DISABLED and not self.gcs_connected:
            return "Arming denied: no connection to the ground control station"
        if mode is FlightMode.MISSION:
            if self.mission.total == 0:
                return "Arming denied: no valid mission"
            max_d = self._params.get("MIS_DIST_1WP")
            wp = self.mission.first_waypoint_ned(self._home_for(est))
            home = self._home_for(est)
            if max_d > 0.0 and wp is not None:
                d = math.hypot(wp[0] - home[0], wp[1] - home[1])
                if d > max_d:
                    return f"Arming denied: first waypoint too far away ({d:.0f} m)"
        if mode is FlightMode.OFFBOARD and not self.offboard.fresh(
            self._peer_now(now_us), self._params.get("COM_OF_LOSS_T")
        ):
            return "Arming denied: no offboard setpoints"
        if mode.is_manual:
            if not self.manual.fresh(self._peer_now(now_us), self._params.get("COM_RC_LOSS_T")):
                return "Arming denied: manual control lost"
            thr = self.manual.sticks.throttle
            if mode in (FlightMode.POSCTL, FlightMode.ALTCTL) and thr > 0.6:
                return "Arming denied: throttle above center"
            if mode not in (FlightMode.POSCTL, FlightMode.ALTCTL) and thr > 0.2:
                return "Arming denied: high throttle"
        return None

    def _home_for(self, est: Estimate) -> Vec3:
        """Home as it will be after arming (PX4 sets home at arming)."""
        return est.pos_ned_m if est.global_position_valid else self.home_ned_m

    def _arm(self, est: Estimate, now_us: int) -> None:
        self.armed = True
        self._taken_off = False
        # PX4: a level already reached at arming only warns (announced on the next tick)
        self._battery_at_arming = self.battery_level
        self._battery_announced = BatteryLevel.NONE
        self._position_failsafe = False
        self._landed_since_us = now_us
        if est.global_position_valid:
            self._set_home(est.pos_ned_m, est.yaw_rad)
        self._yaw = est.yaw_rad
        self._activate(self.mode, est, now_us)
        if self.mode is FlightMode.MISSION and self.mission.state != ACTIVE:
            self._switch(FlightMode.LOITER, est, now_us)

    def _disarm(self, reason: str) -> None:
        self.armed = False
        self._taken_off = False
        self._outbox.append(StatusText(SEV_INFO, f"Disarmed by {reason}"))
        self.mission.pause()
        if self.mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.TAKEOFF, FlightMode.ORBIT,
                         FlightMode.FOLLOW_TARGET):  # fmt: skip
            self.mode = FlightMode.LOITER
        self._follow = None
        self._goto = []
        self._goto_targets = []
        self._takeoff_leg = None
        self._takeoff_z = NAN

    def _set_home(self, ned: Vec3, yaw_rad: float) -> None:
        self.home_ned_m = ned
        self.home_yaw_rad = yaw_rad
        self.home_valid = True

    # ---- modes ----------------------------------------------------------------------------

    def _limits(self, speed_m_s: float) -> MotionLimits:
        s = speed_m_s if _finite(speed_m_s) else self._speed_override_m_s
        return MotionLimits.from_params(self._params, s)

    def _mode_refusal(self, mode: FlightMode, est: Estimate, now_us: int) -> str | None:
        label = mode.label
        if mode.needs_global_position and not self._global_ok(est):
            return f"{label} mode denied: no global position"
        if mode in (FlightMode.RTL, FlightMode.LAND) and not self.armed:
            return f"{label} mode denied: vehicle not armed"
        if mode is FlightMode.RTL and not self.home_valid:
            return "Return mode denied: no home position"
        if mode is FlightMode.MISSION and self.mission.total == 0:
            return "Mission mode denied: no valid mission"
        if mode is FlightMode.FOLLOW_TARGET and (not self.armed or self.landed):
            return "Follow Target mode denied: vehicle not flying"
        if mode is FlightMode.OFFBOARD and self._trajectory is None:
            if not self.offboard.fresh(self._peer_now(now_us), self._params.get("COM_OF_LOSS_T")):
                return "Offboard mode denied: no setpoints"
            if self.offboard.needs_position() and not est.local_position_valid:
                return "Offboard mode denied: no local position"
        if mode.is_manual:
            if not self.manual.fresh(self._peer_now(now_us), self._params.get("COM_RC_LOSS_T")):
                return f"{label} mode denied: no manual control"
            if mode is FlightMode.POSCTL and not est.local_position_valid:
                return "Position mode denied: no local position"
        return None

    def _request_mode(
        self, mode: FlightMode, est: Estimate, now_us: int, restart: bool = False
    ) -> CommandOutcome:
        if mode is self.mode and not restart:
            return CommandOutcome(ACCEPTED)
        reason = self._mode_refusal(mode, est, now_us)
        if reason is not None:
            return self._reject(reason)
        if mode is FlightMode.MISSION and self.armed:
            refusal = self.mission.activate(est, now_us, self.home_ned_m, self.landed)
            if refusal is not None:
                return self._reject(refusal)
            self._leave(self.mode)
            self.mode = mode
            return CommandOutcome(ACCEPTED)
        self._switch(mode, est, now_us)
        return CommandOutcome(ACCEPTED)

    def _leave(self, old: FlightMode) -> None:
        if old is FlightMode.OFFBOARD:
            self._trajectory = None
        if old is FlightMode.FOLLOW_TARGET:
            self._follow = None
        if old is FlightMode.MISSION:
            self.mission.pause()
        elif old is FlightMode.TAKEOFF:
            self._takeoff_z = NAN
            self._takeoff_yaw = NAN
            self._takeoff_leg = None

    def _switch(
        self,
        mode: FlightMode,
        est: Estimate,
        now_us: int,
        text: str | None = None,
        severity: int = SEV_WARNING,
    ) -> None:
        """Enter ``mode`` now (commands and failsafes); ``text`` is announced."""
        if mode is not self.mode:
            self._leave(self.mode)
        self.mode = mode
        if text is not None:
            self._outbox.append(StatusText(severity, text))
        self._activate(mode, est, now_us)

    def _activate(self, mode: FlightMode, est: Estimate, now_us: int) -> None:
        acc = self._params.get("MPC_ACC_HOR")
        if mode is FlightMode.LOITER:
            self._hold_pos = stopping_point(est, acc)
            self._yaw = est.yaw_rad
            self._goto = []
            self._goto_targets = []
        elif mode is FlightMode.TAKEOFF:
            if self.armed:
                if not _finite(self._takeoff_z):
                    self._takeoff_z = self.home_ned_m[2] - self._params.get("MIS_TAKEOFF_ALT")
                self._start_takeoff(est)
        elif mode is FlightMode.MISSION:
            if self.armed and self.mission.state != ACTIVE:
                self._activate_mission_or_hold(est, now_us)
        elif mode is FlightMode.RTL:
            self._rtl = ReturnTask(est, self.home_ned_m, self._params, self._limits(NAN))
        elif mode is FlightMode.LAND:
            x, y, _ = stopping_point(est, acc)
            self._land = LandDescent(x, y, est.yaw_rad)
        elif mode is FlightMode.FOLLOW_TARGET:
            cfg = FollowConfig.from_params(self._params)
            self._follow = FollowTargetTask(cfg, est, self._origin)
        elif mode.is_manual:
            self._stick = StickTask(mode, self._params, est)

    def _start_takeoff(self, est: Estimate) -> None:
        x, y, z = est.pos_ned_m
        target = (x, y, self._takeoff_z)
        if z - self._takeoff_z <= self._params.get("NAV_MC_ALT_RAD"):
            self._takeoff_leg = None  # already higher than the takeoff altitude
            self._switch(FlightMode.LOITER, est, self._last_us, None)
            self._outbox.append(StatusText(SEV_INFO, "Already higher than takeoff altitude"))
            return
        limits = self._limits(NAN).with_climb(self._params.get("MPC_TKO_SPEED"))
        self._takeoff_leg = LegTracker((x, y, z), target, limits, 0.0, est)
        self._yaw = self._takeoff_yaw if _finite(self._takeoff_yaw) else est.yaw_rad

    def _start_goto(self, target: Vec3, est: Estimate, yaw_rad: float) -> None:
        """Hold mode flying to ``target`` (DO_REPOSITION); from the ground, climb first."""
        limits = self._limits(self._goto_speed_m_s)
        here = est.pos_ned_m
        self._yaw = yaw_rad if _finite(yaw_rad) else yaw_towards(here, target, est.yaw_rad)
        if self.landed:
            top = (here[0], here[1], min(target[2], here[2] - self._params.get("MIS_TAKEOFF_ALT")))
            up = limits.with_climb(self._params.get("MPC_TKO_SPEED"))
            self._goto = [LegTracker(here, top, up, 0.0, est)]
            self._goto_targets = [top, target]
        else:
            self._goto = [LegTracker(here, target, limits, 0.0, est)]
            self._goto_targets = [target]
        self._goto_speed_limits = limits
        self._hold_pos = target

    def _run_hold(self, est: Estimate, dt_s: float, landed: bool) -> Setpoint:
        if self._goto:
            leg = self._goto[0]
            sp = leg.step(est, dt_s, self._yaw)
            p = est.pos_ned_m
            end = leg.end
            near = math.dist(p, end) < self._params.get("NAV_MC_ALT_RAD")
            if leg.finished and near:
                self._goto.pop(0)
                self._goto_targets.pop(0)
                if self._goto_targets:
                    nxt = self._goto_targets[0]
                    self._goto = [LegTracker(end, nxt, self._goto_speed_limits, 0.0, est)]
                else:
                    self._hold_pos = end
            return sp
        if landed:
            return IDLE
        return hold_setpoint(self._hold_pos, self._yaw)

    def _run_mode(self, est: Estimate, now_us: int, dt_s: float, landed: bool) -> Setpoint:
        mode = self.mode
        if mode is FlightMode.LOITER:
            return self._run_hold(est, dt_s, landed)
        if mode is FlightMode.TAKEOFF:
            leg = self._takeoff_leg
            if leg is None:
                return IDLE if landed else hold_setpoint(self._hold_pos, self._yaw)
            sp = leg.step(est, dt_s, self._yaw)
            if leg.finished and abs(est.pos_ned_m[2] - leg.end[2]) < self._params.get(
                "NAV_MC_ALT_RAD"
            ):
                self._takeoff_leg = None
                self._switch(FlightMode.LOITER, est, now_us)
                self._hold_pos = leg.end
            return sp
        if mode is FlightMode.MISSION:
            sp = self.mission.update(est, now_us, dt_s, self.home_ned_m, landed)
            self._apply_mission_home(est)
            return sp
        if mode is FlightMode.RTL and self._rtl is not None:
            return self._rtl.step(est, dt_s, now_us, landed)
        if mode is FlightMode.LAND and self._land is not None:
            return IDLE if landed else self._land.step(est, self._params, self.home_ned_m)
        if mode is FlightMode.ORBIT and self._orbit is not None:
            return self._orbit.step(est, dt_s)
        if mode is FlightMode.FOLLOW_TARGET and self._follow is not None:
            return self._run_follow(self._follow, est, now_us, dt_s)
        if mode is FlightMode.OFFBOARD and self._trajectory is not None:
            return self._trajectory.setpoint(now_us)
        if mode is FlightMode.OFFBOARD:
            sp_off = self.offboard.setpoint
            return sp_off if sp_off is not None else hold_setpoint(self._hold_pos, self._yaw)
        if mode.is_manual and self._stick is not None:
            fresh = self.manual.fresh(self._peer_now(now_us), self._params.get("COM_RC_LOSS_T"))
            if fresh:
                sticks = self.manual.sticks
            else:
                climb_mode = mode in (FlightMode.POSCTL, FlightMode.ALTCTL)
                sticks = Sticks(throttle=0.5 if climb_mode else 0.0)
            return self._stick.step(sticks, est, dt_s, landed)
        return IDLE if landed else hold_setpoint(self._hold_pos, self._yaw)

    def _apply_mission_home(self, est: Estimate) -> None:
        m = self.mission
        if m.home_request_current:
            m.home_request_current = False
            if est.global_position_valid:
                self._set_home(est.pos_ned_m, est.yaw_rad)
        if m.home_request is not None:
            lat, lon, alt = m.home_request
            m.home_request = None
            self._set_home(self._origin.to_ned(lat, lon, alt), self.home_yaw_rad)

    # ---- failsafes ------------------------------------------------------------------------
    #
    # Each failsafe is a trigger (an edge: it fires once when its condition appears) and an
    # action from its parameter's table (commander/failsafe.py). The action switches the mode,
    # announced by a STATUSTEXT; the user may switch away afterwards and the failsafe does not
    # fire again until its condition clears and comes back (or, for the battery, worsens).
    # Actions degrade as PX4's: Hold or Return without a global position land; Land without
    # a local position descends (still AUTO.LAND, as PX4 reports Descend).

    def _global_ok(self, est: Estimate) -> bool:
        return est.global_position_valid and self._position.good

    def _fallback(
        self, action: Action, est: Estimate, now_us: int, why: str, severity: int = SEV_CRITICAL
    ) -> None:
        """Switch for a failsafe: 'hold', 'return', 'land', 'disarm' (degrading as PX4)."""
        if action == "disarm":
            self._outbox.append(StatusText(SEV_CRITICAL, f"{why}, disarming"))
            self._disarm("failsafe")
            return
        if action in ("none", "warn"):
            return
        global_ok = self._global_ok(est)
        if action == "return" and global_ok and self.home_valid:
            mode = FlightMode.RTL
        elif action in ("hold", "return") and global_ok:
            mode, action = FlightMode.LOITER, "hold"
        else:
            mode, action = FlightMode.LAND, "land"
        verb = FALLBACK_VERBS[action]
        if mode is FlightMode.LAND and not est.local_position_valid:
            verb = "descending"
        self._switch(mode, est, now_us, f"{why}, {verb}", severity)

    def _failsafe(self, action: Action, est: Estimate, now_us: int, why: str) -> None:
        """A triggered failsafe in flight: act unless the vehicle already does as much.

        PX4's UX rule: already landing, a Return or Hold failsafe only warns; already
        returning, a Return failsafe does not restart the return.
        """
        if action in ("none", "warn"):
            return
        mode = self.mode
        busy = (mode is FlightMode.LAND and ACTION_RANK[action] <= ACTION_RANK["land"]) or (
            mode is FlightMode.RTL and action == "return"
        )
        if busy:
            self._outbox.append(StatusText(SEV_CRITICAL, f"{why}, continuing {mode.label}"))
            return
        self._fallback(action, est, now_us, why)

    def _offboard_loss_action(self, now_us: int) -> Action | Literal["sticks"]:
        act = self._params.get_int("COM_OBL_RC_ACT")
        sticks = self.manual.fresh(self._peer_now(now_us), self._params.get("COM_RC_LOSS_T"))
        if act in (OBL_POSITION, OBL_ALTITUDE, OBL_MANUAL):
            return "sticks" if sticks else "hold"
        return OBL_ACTIONS.get(act, "hold")

    def _check_offboard_loss(self, est: Estimate, now_us: int) -> None:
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
            self._switch(target, est, now_us, why, SEV_CRITICAL)
        elif self.armed and not self.landed:
            self._fallback(action, est, now_us, "Failsafe: offboard lost")
        else:
            self._switch(FlightMode.LOITER, est, now_us, "Failsafe: offboard lost, holding")

    def _check_battery(self, est: Estimate, now_us: int) -> None:
        """Announce a new battery level; at critical/emergency act per COM_LOW_BAT_ACT."""
        level = self.battery_level
        announced = self._battery_announced
        self._battery_announced = level
        if level < announced:
            if level == BatteryLevel.NONE:
                self._outbox.append(StatusText(SEV_INFO, "Battery level recovered"))
            return
        severity, text = BATTERY_TEXTS[level]
        self._outbox.append(StatusText(severity, text))
        if level <= self._battery_at_arming or self.landed:
            return  # PX4: only a level worse than at arming triggers the action
        action = battery_action(self._params.get_int("COM_LOW_BAT_ACT"), level)
        self._failsafe(action, est, now_us, f"Failsafe: {BATTERY_CAUSES.get(level, 'battery')}")

    def _on_link_lost(self, est: Estimate, now_us: int) -> None:
        self._outbox.append(StatusText(SEV_WARNING, "Connection to ground station lost"))
        action = DLL_ACTIONS.get(self._params.get_int("NAV_DLL_ACT"), "none")
        # PX4 ignores the loss when disarmed and while landing (dll_loss_ignored_land)
        if not self.armed or self.landed or self.mode is FlightMode.LAND:
            return
        self._failsafe(action, est, now_us, "Failsafe: data link lost")

    def _check_position(self, est: Estimate, now_us: int, global_ok: bool) -> None:
        """A mode that cannot fly without the position it has lost falls back (PX4's mode
        fallback): Position -> Altitude; the auto modes -> Land (descending without a local
        position); offboard position setpoints -> Land. When the position returns the
        failsafe mode stays until the user switches (announced)."""
        mode = self.mode
        local_ok = est.local_position_valid
        if mode.needs_global_position and not global_ok:
            why = "Failsafe: no global position" if local_ok else "Failsafe: no position"
            self._position_failsafe = True
            self._fallback("land", est, now_us, why)
        elif mode is FlightMode.POSCTL and not local_ok:
            self._position_failsafe = True
            self._switch(
                FlightMode.ALTCTL, est, now_us,
                "Failsafe: no local position, switching to Altitude", SEV_CRITICAL,
            )  # fmt: skip
        elif mode is FlightMode.OFFBOARD and not local_ok and self.offboard.needs_position():
            self._position_failsafe = True
            self._fallback("land", est, now_us, "Failsafe: no local position")
        elif self._position_failsafe and global_ok and local_ok:
            self._position_failsafe = False
            self._outbox.append(
                StatusText(SEV_INFO, f"Global position regained, staying in {mode.label}")
            )

    def _check_failsafes(self, est: Estimate, now_us: int) -> None:
        p = self._params
        global_ok = self._position.update(
            est.global_position_valid, est.eph_m, self._max_eph_m, now_us
        )
        global_ok = global_ok and est.global_position_valid
        if self.battery_level != self._battery_announced and self.armed:
            self._check_battery(est, now_us)
        link = self._link
        if (
            link.seen
            and not link.lost
            and link.check(self._peer_now(now_us), now_us, p.get("COM_DL_LOSS_T"))
        ):
            self._on_link_lost(est, now_us)
        mode = self.mode
        if (
            mode is FlightMode.OFFBOARD
            and self._trajectory is None
            and not self.offboard.fresh(self._peer_now(now_us), p.get("COM_OF_LOSS_T"))
        ):
            self._check_offboard_loss(est, now_us)
            return
        if not self.armed or self.landed:
            return
        if mode.is_manual and not self.manual.fresh(self._peer_now(now_us), p.get("COM_RC_LOSS_T")):
            action = RCL_ACTIONS.get(p.get_int("NAV_RCL_ACT"), "hold")
            if action != "none":
                self._fallback(action, est, now_us, "Failsafe: manual control lost")
            return
        self._check_position(est, now_us, global_ok)

    # ---- geofence -------------------------------------------------------------------------

    def on_geofence_breach(self, breach: GeofenceBreach, est: Estimate, now_us: int) -> None:
        """A predicted or actual fence breach (navigation/geofence.py): act as GF_ACTION says.

        Hold stops at the monitor's safe point outside the zone rather than at the plain
        stopping point, so a predicted breach never becomes an actual one."""
        if breach.action == "none":
            return
        if breach.action == "warn":
            self._outbox.append(StatusText(SEV_CRITICAL, breach.cause))
            return
        self._failsafe(breach.action, est, now_us, breach.cause)
        if self.mode is FlightMode.LOITER:
            self._hold_pos = breach.hold_ned_m
            self._goto = []
            self._goto_targets = []

    # ---- follow target (payload/fire_tracking.py) -----------------------------------------

    def attach_fire_payload(self, detections: DetectionSource, gimbal: GimbalPort) -> None:
        """The payload's detections (the fire-front source of Follow Target) and gimbal."""
        self._fire_detections = detections
        self._gimbal = gimbal

    @property
    def follow_task(self) -> FollowTargetTask | None:
        """The Follow Target task while that mode is active (its source, front estimate)."""
        return self._follow if self.mode is FlightMode.FOLLOW_TARGET else None

    def _run_follow(
        self, task: FollowTargetTask, est: Estimate, now_us: int, dt_s: float
    ) -> Setpoint:
        src = self._fire_detections
        out = task.step(
            est, now_us, dt_s, self.home_ned_m, self._follow_target, self._peer_now(now_us),
            src.records if src is not None else (),
        )  # fmt: skip
        if out.aim is not None and self._gimbal is not None:
            self._gimbal.command(1000, gimbal_command_params(*out.aim), est.yaw_rad)
        for text in out.texts:
            self._outbox.append(StatusText(SEV_INFO, text))
        return out.setpoint

    # ---- onboard trajectories ---------------------------------------------------------------

    def follow_trajectory(
        self,
        traj: TrajectoryReference,
        start_us: int,
        origin_ned_m: Vec3,
        yaw_rad: float,
        ff_lead_s: float | None = None,
    ) -> str | None:
        """Fly ``traj`` (p, v, a about ``origin_ned_m``) from ``start_us`` in Offboard mode.

        The reference is sampled on the sim clock every outer tick and flown with velocity
        and acceleration feedforward, as an offboard trajectory setpoint stream would be but
        without a link in between (benchmarks, analytic references). The acceleration is
        taken ``ff_lead_s`` ahead (None: derived from the attitude loop's lag and the
        velocity loop's D term, see position_control.feedforward_lead_s; 0: no lead). It
        ends when the mode is left; after ``traj.duration_s`` the last point is held.
        Returns a refusal text.
        """
        from autopilot.control.position_control import attitude_lag_s, feedforward_lead_s

        est = self._est
        if not self.armed or self.landed:
            return "Trajectory denied: vehicle not flying"
        if est is None or not est.local_position_valid:
            return "Trajectory denied: no local position"
        if ff_lead_s is None:
            p = self._params
            names = ("MC_ROLL_P", "MC_PITCH_P", "MPC_XY_VEL_D_ACC", "MPC_VELD_LP")
            ff_lead_s = 0.0
            if all(n in p for n in names):
                lag_s = attitude_lag_s(p.get("MC_ROLL_P"), p.get("MC_PITCH_P"))
                ff_lead_s = feedforward_lead_s(
                    lag_s, p.get("MPC_XY_VEL_D_ACC"), p.get("MPC_VELD_LP")
                )
        elif not (math.isfinite(ff_lead_s) and ff_lead_s >= 0.0):
            return "Trajectory denied: feedforward lead must be >= 0 s"
        self._switch(FlightMode.OFFBOARD, est, start_us)  # leaving a mode clears the old one
        self._trajectory = _OnboardTrajectory(traj, start_us, origin_ned_m, yaw_rad, ff_lead_s)
        return None

    @property
    def trajectory_active(self) -> bool:
        return self._trajectory is not None and self.mode is FlightMode.OFFBOARD

    # ---- tick -----------------------------------------------------------------------------

    def _wants_down(self, est: Estimate) -> bool:
        sp = self.setpoint
        if sp.mode is ControlMode.IDLE:
            return True
        if sp.mode in (ControlMode.ATTITUDE, ControlMode.RATES):
            hover = self._params.get("MPC_THR_HOVER") if "MPC_THR_HOVER" in self._params else 0.5
            return sp.thrust < LOW_THRUST_FRACTION * hover
        vz = sp.vel_ned_m_s[2]
        pz = sp.pos_ned_m[2]
        return (_finite(vz) and vz > 0.1) or (_finite(pz) and pz - est.pos_ned_m[2] > 0.2)

    def update(self, est: Estimate, now_us: int, collective_thrust_norm: float) -> Setpoint:
        """One 50 Hz tick: land detector, failsafes, auto-disarm, then the active mode."""
        dt_s = (
            0.02 if self._last_us < 0 else min(max((now_us - self._last_us) * 1e-6, 0.0), DT_MAX_S)
        )
        self._last_us = now_us
        self._est = est
        if not self.home_valid and est.global_position_valid:
            self._set_home(est.pos_ned_m, est.yaw_rad)
        was_landed = self.land_detector.landed
        landed = self.land_detector.update(
            est, dt_s, collective_thrust_norm, self.armed, self._wants_down(est)
        )
        if self.armed and was_landed != landed:
            if landed:
                self._landed_since_us = now_us
                self._outbox.append(StatusText(SEV_INFO, "Landing detected"))
            else:
                self._taken_off = True
                self._outbox.append(StatusText(SEV_INFO, "Takeoff detected"))
        self._check_failsafes(est, now_us)
        if self.armed and landed:
            p = self._params
            delay_s = p.get("COM_DISARM_LAND") if self._taken_off else p.get("COM_DISARM_PRFLT")
            if delay_s > 0.0 and now_us - self._landed_since_us >= delay_s * 1e6:
                self._disarm("landing" if self._taken_off else "auto preflight disarming")
        if not self.armed:
            self.setpoint = IDLE
            return IDLE
        sp = self._run_mode(est, now_us, dt_s, landed)
        self.setpoint = sp
        return sp


__all__ = [
    "LANDED_IN_AIR",
    "LANDED_LANDING",
    "LANDED_ON_GROUND",
    "LANDED_TAKEOFF",
    "MAV_STATE_ACTIVE",
    "MAV_STATE_STANDBY",
    "CommandOutcome",
    "Commander",
    "ItemReached",
    "Outbound",
    "StatusText",
]

"""COMMAND_LONG / COMMAND_INT: one handler per MAV_CMD, answered as PX4's commander does.

A mode change that cannot happen now is TEMPORARILY_REJECTED with a STATUSTEXT saying
why, arming refusals likewise; parameters that make no sense are DENIED (target ranges,
frames and the ground in command_checks.py, with a STATUSTEXT naming the field, before any
state changes); unknown commands are UNSUPPORTED. Duplicates (MAVSDK resends) are
idempotent: re-requesting the active mode, takeoff altitude or orbit does not restart it.
The handlers turn a command into the commander's operations (arm, switch mode, set home)
and the mode tasks' targets; the dispatch table and the payload-command counter are this
module's own state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Final

from autopilot.commander.command_checks import (
    INT32_MAX_F,
    CommandDenied,
    GroundHeight,
    capped_speed,
    check_above_ground,
    check_frame,
    flat_ground,
    given_lat_lon,
    target_down_m,
)
from autopilot.commander.px4_modes import FlightMode, mode_from_base_mode, mode_from_main_sub
from autopilot.mavlink.events import CommandRequest
from autopilot.msg.commander_events import (
    ACCEPTED,
    DENIED,
    SEV_CRITICAL,
    SEV_INFO,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
    CommandOutcome,
)
from autopilot.msg.estimate import Estimate
from autopilot.navigation.flight_tasks import OrbitTask, OrbitYaw

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander

Vec3 = tuple[float, float, float]
NAN: Final = math.nan

# MAV_CMD handled here
CMD_NAV_WAYPOINT: Final = 16
CMD_NAV_RETURN_TO_LAUNCH: Final = 20
CMD_NAV_LAND: Final = 21
CMD_NAV_TAKEOFF: Final = 22
CMD_DO_ORBIT: Final = 34
CMD_DO_SET_MODE: Final = 176
CMD_DO_CHANGE_SPEED: Final = 178
CMD_DO_SET_HOME: Final = 179
CMD_DO_FLIGHTTERMINATION: Final = 185
CMD_DO_REPOSITION: Final = 192
CMD_DO_PAUSE_CONTINUE: Final = 193
CMD_PREFLIGHT_REBOOT_SHUTDOWN: Final = 246
CMD_MISSION_START: Final = 300
CMD_COMPONENT_ARM_DISARM: Final = 400
# camera and gimbal commands the commander accepts and counts when it is used alone; the
# vehicle hands the ones its payload flies (autopilot/payload/payload.py) to the payload first
PAYLOAD_COMMANDS = frozenset({203, 206, 530, 1000, 1001, 2000, 2001, 2500, 2501})

FORCE_MAGIC: Final = 21196  # ARM_DISARM param2: arm without checks / disarm in the air (kill)

ORBIT_DEFAULT_RADIUS_M: Final = 10.0
ORBIT_MIN_RADIUS_M: Final = 1.0  # PX4 FlightTaskOrbit's _radius_min
ORBIT_DEFAULT_SPEED_M_S: Final = 1.0  # PX4 FlightTaskOrbit's default tangential speed
SPEED_TYPES_HORIZONTAL = (0.0, 1.0)  # SPEED_TYPE_AIRSPEED, _GROUNDSPEED (climb/descent: no)
GROUND_NOISE_M: Final = 1.0
"""How far the estimate may sit under the map's ground while landed: a target at the current
altitude (z NaN) is refused only when deeper than this."""

Handler = Callable[[CommandRequest, Estimate, int], CommandOutcome]


def _finite(v: float) -> bool:
    return math.isfinite(v)


def reject(text: str, result: int = TEMPORARILY_REJECTED) -> CommandOutcome:
    """A refusal announced as a critical STATUSTEXT (PX4's mavlink_log_critical)."""
    return CommandOutcome(result, text, SEV_CRITICAL)


class CommandHandler:
    """Dispatches a command to its handler; counts the payload commands accepted alone."""

    def __init__(self, commander: Commander) -> None:
        self._c = commander
        self.payload_commands = 0
        self.ground_height_m: GroundHeight = flat_ground
        """The ground under a target (the navigation map's terrain; the composition root
        attaches it), so a target under the ground is refused."""
        self.path_check: Callable[[Vec3, Vec3], str | None] | None = None
        """Why a straight path (NED start, end) is blocked by the map's obstacles, or None
        (set by the composition root; DO_REPOSITION refuses such a path)."""
        self._table: dict[int, Handler] = {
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

    def handle(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        handler = self._table.get(req.command)
        if handler is not None:
            try:
                return handler(req, est, now_us)
            except CommandDenied as refused:
                return reject(refused.text, DENIED)
        if req.command in PAYLOAD_COMMANDS:
            self.payload_commands += 1
            return CommandOutcome(ACCEPTED)
        return CommandOutcome(UNSUPPORTED)

    def _cmd_arm_disarm(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        p1, p2 = req.params[0], req.params[1]
        action = round(p1) if _finite(p1) else -1
        if action not in (0, 1):
            return reject(f"Unsupported ARM_DISARM param: {p1:.3f}", DENIED)
        forced = _finite(p2) and round(p2) == FORCE_MAGIC
        if action == 1:
            if c.armed:
                return CommandOutcome(ACCEPTED)
            reason = None if forced else c.arming_refusal(est, now_us)
            if reason is not None:
                return reject(reason)
            c._arm(est, now_us)
            return CommandOutcome(ACCEPTED, "Armed by external command", SEV_INFO)
        if not c.armed:
            return CommandOutcome(ACCEPTED)
        if not forced and not c.landed:
            return reject("Disarming denied: not landed")
        c._disarm("kill-switch" if forced and not c.landed else "external command")
        return CommandOutcome(ACCEPTED)

    def _takeoff_target_z(self, req: CommandRequest, est: Estimate) -> tuple[float, str]:
        """Param 7 in the frame's reference, checked, and the STATUSTEXT to send with it.

        As PX4's takeoff: NaN is MIS_TAKEOFF_ALT above home, and an altitude below that
        (a DroneKit ``simple_takeoff(10)`` sends 10 m AMSL) is raised to it with "Using
        minimum takeoff altitude", so a takeoff target is never under the ground; an
        infinite, absurd or out-of-frame one is refused.
        """
        c = self._c
        check_frame(req, "Takeoff")
        given_lat_lon(req, "Takeoff")  # checked; the takeoff itself is vertical, as PX4's
        n, e = est.pos_ned_m[0], est.pos_ned_m[1]
        ground_up_m = self.ground_height_m(n, e)
        home_d = c.home.ned_m[2]
        clearance_m = c._params.get("MIS_TAKEOFF_ALT")
        lowest = min(home_d, -ground_up_m) - clearance_m  # over home and the ground here
        down = target_down_m(
            req, n, e, c._origin, home_d, self.ground_height_m, "Takeoff",
            refuse_underground=False,
        )  # fmt: skip
        if down is None:
            return home_d - clearance_m, ""
        if down > lowest:
            note = f"Using minimum takeoff altitude: {clearance_m:.2f} m"
            return lowest, note if down > lowest + 0.1 else ""
        return down, ""

    def _cmd_takeoff(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        tasks = c.tasks
        if not c.armed:
            return reject("Takeoff denied: vehicle not armed")
        target_z, note = self._takeoff_target_z(req, est)
        reason = c._mode_refusal(FlightMode.TAKEOFF, est, now_us)
        if reason is not None:
            return reject(reason)
        done = CommandOutcome(ACCEPTED, note, SEV_CRITICAL) if note else CommandOutcome(ACCEPTED)
        yaw_deg = req.params[3]
        tasks.takeoff_yaw = math.radians(yaw_deg) if _finite(yaw_deg) else NAN
        if c.mode is FlightMode.TAKEOFF and abs(target_z - tasks.takeoff_z) < 1e-3:
            return done  # a resend: keep climbing
        tasks.takeoff_z = target_z
        if c.mode is FlightMode.TAKEOFF:
            tasks.start_takeoff(est)
        else:
            c._switch(FlightMode.TAKEOFF, est, now_us)
        return done

    def _cmd_land(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self._c.armed:
            return reject("Land denied: vehicle not armed")
        out = self._c._request_mode(FlightMode.LAND, est, now_us)
        if out.result == ACCEPTED:
            return CommandOutcome(ACCEPTED, "Landing at current position", SEV_INFO)
        return out

    def _cmd_rtl(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        if not self._c.armed:
            return reject("Return denied: vehicle not armed")
        out = self._c._request_mode(FlightMode.RTL, est, now_us)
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
            return reject("Unsupported mode", DENIED)
        if mode is FlightMode.ORBIT and self._c.mode is not FlightMode.ORBIT:
            return reject("Orbit mode needs DO_ORBIT")
        return self._c._request_mode(mode, est, now_us)

    def _command_position(
        self, req: CommandRequest, est: Estimate, what: str, *, honour_frame: bool = True
    ) -> Vec3:
        """Target of DO_REPOSITION / DO_ORBIT centre: x/y/z with "current" defaults, checked
        (raises :class:`CommandDenied` naming the field).

        ``honour_frame=False`` reads z as AMSL whatever the frame, as PX4 does for every
        COMMAND_INT: MAVSDK's ``do_orbit`` sends an AMSL altitude in the frame it leaves at
        its default, GLOBAL_RELATIVE_ALT. The frame must still be a global one.
        """
        c = self._c
        origin = c._origin
        check_frame(req, what)
        here = est.pos_ned_m
        lat_lon = given_lat_lon(req, what)
        if lat_lon is None:
            n, e = here[0], here[1]
        else:
            n, e, _ = origin.to_ned(lat_lon[0], lat_lon[1], origin.alt_m)
        ground = self.ground_height_m
        d = target_down_m(
            req, n, e, origin, c.home.ned_m[2], ground, what, honour_frame=honour_frame
        )
        if d is None:  # keep the current altitude; on the ground it is the ground
            d = here[2]
            check_above_ground(d - GROUND_NOISE_M, ground(n, e), what)
        return (n, e, d)

    def _max_speed_m_s(self) -> float:
        return self._c._params.get("MPC_XY_VEL_MAX")

    def _cmd_reposition(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        if not c.armed:
            return reject("Reposition denied: vehicle not armed")
        reason = c._mode_refusal(FlightMode.LOITER, est, now_us)
        if reason is not None:
            return reject(reason)
        target = self._command_position(req, est, "Reposition")
        blocked = self.path_check(est.pos_ned_m, target) if self.path_check else None
        if blocked is not None:
            return reject(f"Reposition denied: {blocked}", DENIED)
        speed = req.params[0]
        if math.isinf(speed):
            return reject(f"Reposition denied: speed {speed:g} invalid", DENIED)
        # MAVLink: a speed below 0 (-1) is the default; PX4 caps at MPC_XY_VEL_MAX
        speed = min(speed, self._max_speed_m_s()) if speed > 0.0 else NAN
        c.tasks.goto_speed_m_s = speed
        yaw = req.params[3]
        if c.mode is not FlightMode.LOITER:
            c._switch(FlightMode.LOITER, est, now_us)
        c.tasks.start_goto(target, est, yaw if _finite(yaw) else NAN)
        return CommandOutcome(ACCEPTED)

    def _orbit_radius_m(
        self, radius: float, prev: OrbitTask | None, center: Vec3, est: Estimate
    ) -> float:
        """Param 1 (NaN or 0: the current orbit's, else the distance to the centre), refused
        outside PX4's [1 m, MC_ORBIT_RAD_MAX] ("Orbit radius limit exceeded")."""
        if math.isinf(radius):
            raise CommandDenied(f"Orbit denied: radius {radius:g} invalid")
        if math.isnan(radius) or radius == 0.0:
            if prev is not None:
                return prev.radius_m
            here = est.pos_ned_m
            dist = math.hypot(here[0] - center[0], here[1] - center[1])
            radius = dist if dist >= ORBIT_MIN_RADIUS_M else ORBIT_DEFAULT_RADIUS_M
        r_max = self._c._params.get("MC_ORBIT_RAD_MAX")
        if not ORBIT_MIN_RADIUS_M <= abs(radius) <= r_max:
            raise CommandDenied(
                f"Orbit denied: radius {abs(radius):.7g} m not in {ORBIT_MIN_RADIUS_M:g}.."
                f"{r_max:g} m"
            )
        return radius

    def _cmd_orbit(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        tasks = c.tasks
        if not c.armed or c.landed:
            return reject("Orbit denied: vehicle not flying")
        reason = c._mode_refusal(FlightMode.ORBIT, est, now_us)
        if reason is not None:
            return reject(reason)
        radius, speed, yaw_b = req.params[0], req.params[1], req.params[2]
        center = self._command_position(req, est, "Orbit", honour_frame=False)
        prev = tasks.orbit if c.mode is FlightMode.ORBIT else None
        x, y = req.params[4], req.params[5]
        keep_center = prev is not None and (
            not (_finite(x) and _finite(y)) or (req.is_int and x >= INT32_MAX_F)
        )
        if keep_center and prev is not None:
            center = (prev.center[0], prev.center[1], center[2])
        if prev is not None and math.isnan(req.params[6]):
            center = (center[0], center[1], prev.z_m)  # NaN altitude: the orbit's, as PX4
        radius = self._orbit_radius_m(radius, prev, center, est)
        if math.isinf(speed):
            return reject(f"Orbit denied: speed {speed:g} invalid", DENIED)
        if math.isnan(speed) or speed == 0.0:
            speed = prev.speed_m_s if prev is not None else ORBIT_DEFAULT_SPEED_M_S
        else:  # PX4 caps |v| at MPC_XY_VEL_MAX (the task then keeps v^2 / r within limits)
            speed = capped_speed(speed, self._max_speed_m_s())
        try:
            yaw_mode = OrbitYaw(int(yaw_b)) if _finite(yaw_b) else OrbitYaw.FRONT_TO_CENTER
        except ValueError:
            yaw_mode = OrbitYaw.FRONT_TO_CENTER
        if speed < 0.0:  # a negative speed flies the other way round, as PX4
            radius, speed = -radius, -speed
        limits = tasks.limits(NAN)
        if (
            prev is not None
            and prev.center == (center[0], center[1])
            and prev.z_m == center[2]
            and abs(prev.radius_m - abs(radius)) < 1e-6
        ):
            prev.set_speed(speed)  # a resend or a speed change: keep circling smoothly
        else:
            tasks.orbit = OrbitTask(
                (center[0], center[1]), center[2], radius, speed, yaw_mode, limits, est
            )
        if c.mode is not FlightMode.ORBIT:
            c._switch(FlightMode.ORBIT, est, now_us)
        return CommandOutcome(ACCEPTED)

    def _cmd_set_home(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        home = c.home
        p1 = req.params[0]
        if _finite(p1) and p1 > 0.5:
            if not est.global_position_valid:
                return reject("Set home denied: no global position")
            home.set(est.pos_ned_m, est.yaw_rad)
            return CommandOutcome(ACCEPTED)
        check_frame(req, "Set home")
        lat_lon = given_lat_lon(req, "Set home")
        if lat_lon is None:
            return reject("Set home denied: position missing", DENIED)
        origin = c._origin
        n, e, _ = origin.to_ned(lat_lon[0], lat_lon[1], origin.alt_m)
        d = target_down_m(req, n, e, origin, home.ned_m[2], self.ground_height_m, "Set home")
        if d is None:
            return reject("Set home denied: altitude missing", DENIED)
        yaw_deg = req.params[3]
        yaw = math.radians(yaw_deg) if _finite(yaw_deg) else home.yaw_rad
        home.set((n, e, d), yaw)
        return CommandOutcome(ACCEPTED)

    def _cmd_change_speed(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        tasks = c.tasks
        kind, speed = req.params[0], req.params[1]
        if not math.isnan(kind) and kind not in SPEED_TYPES_HORIZONTAL:
            return reject(f"Speed change denied: speed type {kind:g} unsupported", DENIED)
        if math.isnan(speed) or speed == -1.0:
            return CommandOutcome(ACCEPTED)  # no change
        text = ""
        if speed == -2.0:
            new = NAN
        elif 0.0 < speed < math.inf:
            v_max = self._max_speed_m_s()
            new = min(speed, v_max)
            if new < speed:
                text = f"Speed limited to {v_max:g} m/s (MPC_XY_VEL_MAX)"
        else:
            return reject(f"Speed change denied: speed {speed:g} m/s", DENIED)
        tasks.speed_override_m_s = new
        c.mission.speed_m_s = new
        if c.mode is FlightMode.LOITER and tasks.goto_targets:
            tasks.goto_speed_m_s = NAN
            tasks.start_goto(tasks.goto_targets[-1], est, tasks.yaw)
        return CommandOutcome(ACCEPTED, text, SEV_INFO) if text else CommandOutcome(ACCEPTED)

    def _cmd_reboot(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        p1 = req.params[0]
        action = round(p1) if _finite(p1) else 0
        if action == 0:
            return CommandOutcome(ACCEPTED)
        if action not in (1, 2, 3):
            return CommandOutcome(DENIED)
        if self._c.armed:
            return reject("Reboot denied: vehicle armed", DENIED)
        self._c.reboot_requested = True
        return CommandOutcome(ACCEPTED)

    def _cmd_mission_start(self, req: CommandRequest, est: Estimate, now_us: int) -> CommandOutcome:
        c = self._c
        total = c.mission.total
        if total == 0:
            return reject("Mission start denied: no valid mission", DENIED)
        first = req.params[0]
        if not (_finite(first) and -1.0 <= first < total):
            return reject(f"Mission start denied: item {first:g} not in plan", DENIED)
        if first >= 0:
            c.mission.set_current(int(first))
        if not c.armed:
            reason = c.arming_refusal(est, now_us, FlightMode.MISSION)
            if reason is not None:
                return reject(reason)
            c._switch(FlightMode.MISSION, est, now_us)
            c._arm(est, now_us)
            return CommandOutcome(ACCEPTED)
        return c._request_mode(FlightMode.MISSION, est, now_us, restart=first >= 0)

    def _cmd_pause_continue(
        self, req: CommandRequest, est: Estimate, now_us: int
    ) -> CommandOutcome:
        c = self._c
        p1 = req.params[0]
        if _finite(p1) and round(p1) == 0:
            if not c.armed:
                return reject("Pause denied: vehicle not armed")
            return c._request_mode(FlightMode.LOITER, est, now_us)
        if _finite(p1) and round(p1) == 1:
            if not c.armed:
                return reject("Continue denied: vehicle not armed")
            return c._request_mode(FlightMode.MISSION, est, now_us)
        return reject(f"Unsupported PAUSE_CONTINUE param: {p1:g}", DENIED)

    def _cmd_flight_termination(
        self, req: CommandRequest, est: Estimate, now_us: int
    ) -> CommandOutcome:
        p1 = req.params[0]
        if not (_finite(p1) and p1 > 0.5) or not self._c.armed:
            return CommandOutcome(DENIED)
        self._c._disarm("flight termination")
        return CommandOutcome(ACCEPTED, "Flight termination: motors stopped", SEV_CRITICAL)

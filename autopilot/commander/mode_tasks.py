"""What each flight mode flies: the per-mode state, entering and leaving a mode, one tick.

Hold (with DO_REPOSITION's go-to legs), Takeoff, Mission, Return, Land, Orbit, Follow
Target, Offboard (link setpoints or an onboard trajectory) and the manual modes each keep
their task here (navigation/flight_tasks.py, payload/fire_tracking.py); the commander
decides *which* mode is active (commander.py, modes.py) and this module flies it. The
state is the tasks' own; what it reads of the vehicle (armed, landed, home, the mission,
the links' inputs, a mode switch when Takeoff ends) it reads through the commander it
belongs to.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Final

from autopilot.commander.manual import Sticks, StickTask
from autopilot.commander.onboard_trajectory import OnboardTrajectory
from autopilot.commander.px4_modes import FlightMode
from autopilot.msg.commander_events import SEV_INFO, StatusText
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import IDLE, Setpoint
from autopilot.navigation.flight_tasks import (
    LandDescent,
    LegTracker,
    MotionLimits,
    OrbitTask,
    ReturnTask,
    hold_setpoint,
    stopping_point,
    yaw_towards,
)
from autopilot.navigation.mission_executor import ACTIVE

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander

Vec3 = tuple[float, float, float]
NAN: Final = math.nan


def _finite(v: float) -> bool:
    return math.isfinite(v)


class ModeTasks:
    """The flight tasks of the modes and the state they carry between ticks."""

    def __init__(self, commander: Commander) -> None:
        self._c = commander
        params = commander._params
        self._params = params
        self.speed_override_m_s = NAN  # DO_CHANGE_SPEED's, NaN: the parameters' speeds
        self.hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self.yaw = 0.0  # the yaw Hold and Takeoff keep
        self.goto: list[LegTracker] = []
        self.goto_targets: list[Vec3] = []
        self.goto_speed_m_s = NAN
        self.goto_speed_limits = MotionLimits.from_params(params)
        self.takeoff_yaw = NAN
        self.takeoff_leg: LegTracker | None = None
        self.takeoff_z = NAN
        self.land: LandDescent | None = None
        self.rtl: ReturnTask | None = None
        self.orbit: OrbitTask | None = None
        self.stick: StickTask | None = None
        self.trajectory: OnboardTrajectory | None = None

    def limits(self, speed_m_s: float) -> MotionLimits:
        s = speed_m_s if _finite(speed_m_s) else self.speed_override_m_s
        return MotionLimits.from_params(self._params, s)

    def clear_hold_legs(self) -> None:
        self.goto = []
        self.goto_targets = []

    def on_disarm(self) -> None:
        """Disarming ends a go-to and a takeoff (Hold and Takeoff restart from scratch)."""
        self.goto = []
        self.goto_targets = []
        self.takeoff_leg = None
        self.takeoff_z = NAN

    # ---- entering and leaving a mode ----------------------------------------------------

    def leave(self, old: FlightMode) -> None:
        c = self._c
        if old is FlightMode.OFFBOARD:
            self.trajectory = None
        if old is FlightMode.FOLLOW_TARGET:
            c.follow.task = None
        if old is FlightMode.MISSION:
            c.mission.pause()
        elif old is FlightMode.TAKEOFF:
            self.takeoff_z = NAN
            self.takeoff_yaw = NAN
            self.takeoff_leg = None

    def activate(self, mode: FlightMode, est: Estimate, now_us: int) -> None:
        c = self._c
        p = self._params
        acc = p.get("MPC_ACC_HOR")
        if mode is FlightMode.LOITER:
            self.hold_pos = stopping_point(est, acc)
            self.yaw = est.yaw_rad
            self.goto = []
            self.goto_targets = []
        elif mode is FlightMode.TAKEOFF:
            if c.armed:
                if not _finite(self.takeoff_z):
                    self.takeoff_z = c.home.ned_m[2] - p.get("MIS_TAKEOFF_ALT")
                self.start_takeoff(est)
        elif mode is FlightMode.MISSION:
            if c.armed and c.mission.state != ACTIVE:
                c._activate_mission_or_hold(est, now_us)
        elif mode is FlightMode.RTL:
            self.rtl = ReturnTask(est, c.home.ned_m, p, self.limits(NAN))
        elif mode is FlightMode.LAND:
            x, y, _ = stopping_point(est, acc)
            self.land = LandDescent(x, y, est.yaw_rad)
        elif mode is FlightMode.FOLLOW_TARGET:
            c.follow.start(p, est, c._origin)
        elif mode.is_manual:
            self.stick = StickTask(mode, p, est)

    def start_takeoff(self, est: Estimate) -> None:
        c = self._c
        p = self._params
        x, y, z = est.pos_ned_m
        target = (x, y, self.takeoff_z)
        if z - self.takeoff_z <= p.get("NAV_MC_ALT_RAD"):
            self.takeoff_leg = None  # already higher than the takeoff altitude
            c._switch(FlightMode.LOITER, est, c._last_us, None)
            c._outbox.append(StatusText(SEV_INFO, "Already higher than takeoff altitude"))
            return
        limits = self.limits(NAN).with_climb(p.get("MPC_TKO_SPEED"))
        self.takeoff_leg = LegTracker((x, y, z), target, limits, 0.0, est)
        self.yaw = self.takeoff_yaw if _finite(self.takeoff_yaw) else est.yaw_rad

    def start_goto(self, target: Vec3, est: Estimate, yaw_rad: float) -> None:
        """Hold mode flying to ``target`` (DO_REPOSITION); from the ground, climb first."""
        p = self._params
        limits = self.limits(self.goto_speed_m_s)
        here = est.pos_ned_m
        self.yaw = yaw_rad if _finite(yaw_rad) else yaw_towards(here, target, est.yaw_rad)
        if self._c.landed:
            top = (here[0], here[1], min(target[2], here[2] - p.get("MIS_TAKEOFF_ALT")))
            up = limits.with_climb(p.get("MPC_TKO_SPEED"))
            self.goto = [LegTracker(here, top, up, 0.0, est)]
            self.goto_targets = [top, target]
        else:
            self.goto = [LegTracker(here, target, limits, 0.0, est)]
            self.goto_targets = [target]
        self.goto_speed_limits = limits
        self.hold_pos = target

    # ---- one tick -------------------------------------------------------------------------

    def _run_hold(self, est: Estimate, dt_s: float, landed: bool) -> Setpoint:
        if self.goto:
            leg = self.goto[0]
            sp = leg.step(est, dt_s, self.yaw)
            p = est.pos_ned_m
            end = leg.end
            near = math.dist(p, end) < self._params.get("NAV_MC_ALT_RAD")
            if leg.finished and near:
                self.goto.pop(0)
                self.goto_targets.pop(0)
                if self.goto_targets:
                    nxt = self.goto_targets[0]
                    self.goto = [LegTracker(end, nxt, self.goto_speed_limits, 0.0, est)]
                else:
                    self.hold_pos = end
            return sp
        if landed:
            return IDLE
        return hold_setpoint(self.hold_pos, self.yaw)

    def run(self, est: Estimate, now_us: int, dt_s: float, landed: bool) -> Setpoint:
        """The active mode's setpoint for this tick."""
        c = self._c
        mode = c.mode
        if mode is FlightMode.LOITER:
            return self._run_hold(est, dt_s, landed)
        if mode is FlightMode.TAKEOFF:
            leg = self.takeoff_leg
            if leg is None:
                return IDLE if landed else hold_setpoint(self.hold_pos, self.yaw)
            sp = leg.step(est, dt_s, self.yaw)
            if leg.finished and abs(est.pos_ned_m[2] - leg.end[2]) < self._params.get(
                "NAV_MC_ALT_RAD"
            ):
                self.takeoff_leg = None
                c._switch(FlightMode.LOITER, est, now_us)
                self.hold_pos = leg.end
            return sp
        if mode is FlightMode.MISSION:
            home = c.home
            sp = c.mission.update(est, now_us, dt_s, home.ned_m, landed)
            home.apply_mission_requests(c.mission, est, c._origin)
            return sp
        if mode is FlightMode.RTL and self.rtl is not None:
            return self.rtl.step(est, dt_s, now_us, landed)
        if mode is FlightMode.LAND and self.land is not None:
            return IDLE if landed else self.land.step(est, self._params, c.home.ned_m)
        if mode is FlightMode.ORBIT and self.orbit is not None:
            return self.orbit.step(est, dt_s)
        follow = c.follow.task
        if mode is FlightMode.FOLLOW_TARGET and follow is not None:
            return c.follow.step(
                follow, est, now_us, dt_s, c.home.ned_m, c._peer_now(now_us), c._outbox
            )
        if mode is FlightMode.OFFBOARD and self.trajectory is not None:
            return self.trajectory.setpoint(now_us)
        if mode is FlightMode.OFFBOARD:
            sp_off = c.offboard.setpoint
            return sp_off if sp_off is not None else hold_setpoint(self.hold_pos, self.yaw)
        if mode.is_manual and self.stick is not None:
            manual = c.manual
            fresh = manual.fresh(c._peer_now(now_us), self._params.get("COM_RC_LOSS_T"))
            if fresh:
                sticks = manual.sticks
            else:
                climb_mode = mode in (FlightMode.POSCTL, FlightMode.ALTCTL)
                sticks = Sticks(throttle=0.5 if climb_mode else 0.0)
            return self.stick.step(sticks, est, dt_s, landed)
        return IDLE if landed else hold_setpoint(self.hold_pos, self.yaw)

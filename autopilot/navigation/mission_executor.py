"""Flies the stored mission item by item, as PX4's navigator does for a multicopter.

NAV items (waypoint, loiter, delay, takeoff, land, return) produce setpoints until they
are done; DO items (jump, speed, home, payload) act at once. Each finished item is
announced with :class:`ItemReached`; ``state`` follows MISSION_STATE (NOT_STARTED, ACTIVE,
PAUSED, COMPLETE) for MISSION_CURRENT. Started on the ground without a takeoff item, the
vehicle first climbs vertically to max(first waypoint altitude, MIS_TAKEOFF_ALT above
home), as PX4 does. After the last item the vehicle holds where it is (or stays landed).
"""

from __future__ import annotations

import math
import struct
import zlib
from enum import Enum
from typing import Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.commander_events import (
    SEV_INFO,
    SEV_WARNING,
    ItemReached,
    Outbound,
    PayloadCommand,
    StatusText,
)
from autopilot.msg.estimate import Estimate
from autopilot.msg.mission_item import MissionItem
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.navigation.flight_tasks import (
    LandDescent,
    LegTracker,
    MotionLimits,
    ReturnPhase,
    ReturnTask,
    hold_setpoint,
    stopping_point,
    yaw_towards,
)
from autopilot.navigation.leg_timing import min_leg_time_s, required_cruise_m_s
from autopilot.navigation.mission_validation import (
    CONDITION_DELAY,
    DO_CHANGE_SPEED,
    DO_JUMP,
    DO_SET_HOME,
    NAV_COMMANDS,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    NAV_WITH_POSITION,
    PAYLOAD_COMMANDS,
)
from autopilot.params.registry import ParamStore

Vec3 = tuple[float, float, float]
NAN: Final = math.nan

# MISSION_STATE
NO_MISSION: Final = 1
NOT_STARTED: Final = 2
ACTIVE: Final = 3
PAUSED: Final = 4
COMPLETE: Final = 5

FRAMES_AMSL = frozenset({0, 5})
STRAIGHT_TURN_RAD: Final = math.radians(15.0)  # fly-through at full speed below this turn angle


class Stage(Enum):
    TAKEOFF = 1  # vertical climb (implicit before the first item, or a NAV_TAKEOFF)
    GOTO = 2  # flying the leg to the item's position
    HOLD = 3  # waiting a fixed time (hold time, loiter time, delay)
    LOITER = 4  # holding for ever (NAV_LOITER_UNLIM, autocontinue 0)
    DESCEND = 5  # landing
    RETURN = 6  # NAV_RETURN_TO_LAUNCH
    DONE = 7  # mission complete


class FlightPhase(Enum):
    """What EXTENDED_SYS_STATE.landed_state should say while in the air."""

    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


def plan_id(items: tuple[MissionItem, ...]) -> int:
    """A 32-bit id of the plan's content (MISSION_CURRENT.mission_id); 0 for no plan."""
    if not items:
        return 0
    crc = 0
    for it in items:
        crc = zlib.crc32(
            struct.pack(
                "<HHBB4fiif",
                it.command, it.seq, it.frame, it.autocontinue, it.param1, it.param2,
                it.param3, it.param4, it.x, it.y, it.z,
            ),
            crc,
        )  # fmt: skip
    return crc or 1


class MissionExecutor:
    """Executes one mission plan; the commander drives it while in AUTO.MISSION."""

    def __init__(self, params: ParamStore, origin: GeoOrigin) -> None:
        self._params = params
        self._origin = origin
        self.items: tuple[MissionItem, ...] = ()
        self.current_seq = 0
        self.state = NO_MISSION
        self.mission_id = 0
        self.speed_m_s = NAN  # DO_CHANGE_SPEED override (NaN: MPC_XY_CRUISE)
        self.home_request: tuple[float, float, float] | None = None  # (lat, lon, alt AMSL)
        self.home_request_current = False
        self.payload_log: list[tuple[int, int]] = []  # (seq, command) of ignored payload items
        self._jumps: dict[int, int] = {}
        self._outbox: list[Outbound] = []
        self._stage = Stage.DONE
        self._leg: LegTracker | None = None
        self._hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self._yaw = NAN
        self._until_us = 0
        self._target: Vec3 = (0.0, 0.0, 0.0)
        self._prev_wp: Vec3 | None = None
        self._land: LandDescent | None = None
        self._rtl: ReturnTask | None = None
        self._takeoff_then_item = False
        self._last_setpoint = Setpoint(ControlMode.IDLE)
        self._shown_seq: tuple[int, ...] | None = None
        self._inserted: frozenset[int] = frozenset()
        self._uploaded_n = 0
        # 4-D timing (docs/timed_missions.md): DO_CHANGE_SPEED param4 = next leg's time
        self._pending_leg_s = NAN
        self._deadline_us: int | None = None
        self._chain_us: int | None = None  # the last timed arrival, if the next leg follows on
        self.timing_log: list[tuple[int, float, float]] = []
        """(seq, scheduled arrival s, actual arrival s) of every timed waypoint."""

    # ---- plan management ----------------------------------------------------------------

    @property
    def total(self) -> int:
        """Items of the plan as uploaded (a rerouted plan flies more, see set_plan)."""
        return self._uploaded_n if self._shown_seq is not None else len(self.items)

    @property
    def shown_seq(self) -> int:
        """``current_seq`` in the uploaded plan's numbering (MISSION_CURRENT)."""
        m = self._shown_seq
        if m is None or not self.items:
            return self.current_seq
        return m[min(self.current_seq, len(m) - 1)]

    @property
    def stage(self) -> Stage:
        return self._stage

    def set_plan(
        self, items: tuple[MissionItem, ...], uploaded: tuple[MissionItem, ...] | None = None
    ) -> None:
        """A new plan: start from its ``current`` item (else 0); not started until activated.

        ``uploaded``: the plan as the ground station sent it when ``items`` is that plan
        with detour waypoints inserted (autopilot/planner.reroute_mission). The executor
        flies ``items`` but reports progress in the uploaded numbering: a detour waypoint
        shows as the item its leg leads to and is never announced as reached."""
        self.items = tuple(items)
        self._shown_seq, self._inserted = _seq_map(self.items, uploaded)
        self._uploaded_n = len(uploaded) if uploaded is not None else len(self.items)
        self.mission_id = plan_id(uploaded if uploaded is not None else self.items)
        self._reset_counters()
        start = next((i for i, it in enumerate(self.items) if it.current), 0)
        self.current_seq = start
        self.state = NOT_STARTED if self.items else NO_MISSION
        self._stage = Stage.DONE
        self._prev_wp = None

    def clear(self) -> None:
        self.set_plan(())

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT (uploaded numbering): the next item to fly; False when out of
        range. On a rerouted plan it starts with the detour leading to that item."""
        if not 0 <= seq < self.total:
            return False
        m = self._shown_seq
        self.current_seq = seq if m is None else m.index(seq)
        self._prev_wp = None
        if self.state == COMPLETE:
            self.state = NOT_STARTED
        return True

    def _reset_counters(self) -> None:
        self._jumps = {
            i: int(it.param2) for i, it in enumerate(self.items) if it.command == DO_JUMP
        }
        self.speed_m_s = NAN

    def drain(self) -> list[Outbound]:
        out = self._outbox
        self._outbox = []
        return out

    # ---- activation ---------------------------------------------------------------------

    def first_waypoint_ned(self, home_ned: Vec3) -> Vec3 | None:
        """Position of the first positional NAV item from ``current_seq`` (None: none)."""
        for it in self.items[self.current_seq :]:
            if it.command in NAV_WITH_POSITION and not (it.x == 0 and it.y == 0):
                return self.item_ned(it, home_ned)
        return None

    def activate(self, est: Estimate, now_us: int, home_ned: Vec3, landed: bool) -> str | None:
        """Start or resume at ``current_seq``; returns a refusal reason, or None."""
        if not self.items:
            return "Mission start denied: no valid mission"
        if self.state == COMPLETE:
            self.current_seq = 0
            self._reset_counters()
        if landed:
            max_d = self._params.get("MIS_DIST_1WP")
            wp = self.first_waypoint_ned(home_ned)
            if max_d > 0.0 and wp is not None:
                d = math.hypot(wp[0] - home_ned[0], wp[1] - home_ned[1])
                if d > max_d:
                    return f"Mission start denied: first waypoint too far away ({d:.0f} m)"
        self.state = ACTIVE
        self._prev_wp = None
        self._yaw = est.yaw_rad
        if landed and self._first_nav_command() != NAV_TAKEOFF:
            self._start_takeoff(est, self._implicit_takeoff_z(home_ned), then_item=True)
            return None
        self._enter_item(est, now_us, home_ned)
        return None

    def _first_nav_command(self) -> int | None:
        for it in self.items[self.current_seq :]:
            if it.command in NAV_COMMANDS:
                return it.command
        return None

    def pause(self) -> None:
        """The mode was left while flying the mission."""
        if self.state == ACTIVE:
            self.state = PAUSED

    def _implicit_takeoff_z(self, home_ned: Vec3) -> float:
        z = home_ned[2] - self._params.get("MIS_TAKEOFF_ALT")
        wp = self.first_waypoint_ned(home_ned)
        if wp is not None and not math.isnan(wp[2]):
            z = min(z, wp[2])  # NED: higher is more negative
        return z

    # ---- items --------------------------------------------------------------------------

    def item_ned(self, it: MissionItem, home_ned: Vec3) -> Vec3:
        """NED of a positional item (z NaN when the item has no altitude)."""
        o = self._origin
        n, e, _ = o.to_ned(it.lat_deg, it.lon_deg, o.alt_m)
        if math.isnan(it.z):
            return (n, e, NAN)
        d = o.alt_m - it.z if it.frame in FRAMES_AMSL else home_ned[2] - it.z
        return (n, e, d)

    def _limits(self) -> MotionLimits:
        return MotionLimits.from_params(self._params, self.speed_m_s)

    def _reached(self, seq: int) -> None:
        if seq in self._inserted:
            return  # a detour waypoint: not an item of the uploaded plan
        m = self._shown_seq
        self._outbox.append(ItemReached(seq if m is None else m[seq]))

    def _start_takeoff(self, est: Estimate, target_z: float, then_item: bool) -> None:
        x, y, z = est.pos_ned_m
        limits = self._limits().with_climb(self._params.get("MPC_TKO_SPEED"))
        self._target = (x, y, target_z)
        self._leg = LegTracker((x, y, z), self._target, limits, 0.0, est)
        self._stage = Stage.TAKEOFF
        self._takeoff_then_item = then_item

    def _advance(self, est: Estimate, now_us: int, home_ned: Vec3) -> None:
        self.current_seq += 1
        self._enter_item(est, now_us, home_ned)

    def _enter_item(self, est: Estimate, now_us: int, home_ned: Vec3) -> None:
        """Run DO items at ``current_seq`` until a NAV item starts or the plan ends."""
        budget = 4 * len(self.items) + 4  # DO_JUMP loops without NAV items end here
        while budget > 0:
            budget -= 1
            if self.current_seq >= len(self.items):
                self._finish(est)
                return
            it = self.items[self.current_seq]
            if it.command in NAV_COMMANDS:
                self._start_nav(it, est, now_us, home_ned)
                return
            if it.command == DO_JUMP:
                remaining = self._jumps.get(self.current_seq, 0)
                if remaining != 0:
                    if remaining > 0:
                        self._jumps[self.current_seq] = remaining - 1
                    self.current_seq = int(it.param1)
                    continue
                self.current_seq += 1
                continue
            if it.command == CONDITION_DELAY:
                self._begin_hold(est, now_us, it.param1)
                return
            self._do_item(it, home_ned)
            self._reached(self.current_seq)
            self.current_seq += 1
        self._outbox.append(StatusText(SEV_WARNING, "Mission: DO_JUMP loop without waypoints"))
        self.current_seq = len(self.items)
        self._finish(est)

    def _do_item(self, it: MissionItem, home_ned: Vec3) -> None:
        if it.command == DO_CHANGE_SPEED:
            if it.param2 > 0.0:
                self.speed_m_s = it.param2
            elif it.param2 == -2.0:
                self.speed_m_s = NAN
            if it.param4 > 0.0:  # NaN and 0: an ordinary speed change
                self._pending_leg_s = it.param4
        elif it.command == DO_SET_HOME:
            if it.param1 == 1.0:
                self.home_request_current = True
            else:
                home_amsl = self._origin.alt_m - home_ned[2]
                alt = it.z if it.frame in FRAMES_AMSL else home_amsl + it.z
                self.home_request = (it.lat_deg, it.lon_deg, alt)
        elif it.command in PAYLOAD_COMMANDS:
            # the vehicle hands camera / gimbal items to its payload (autopilot/payload/payload.py)
            self.payload_log.append((it.seq, it.command))
            p7 = (it.param1, it.param2, it.param3, it.param4, float(it.x), float(it.y), it.z)
            self._outbox.append(PayloadCommand(it.seq, it.command, p7))

    def _start_nav(self, it: MissionItem, est: Estimate, now_us: int, home_ned: Vec3) -> None:
        cmd = it.command
        here = est.pos_ned_m
        if cmd == NAV_DELAY:
            self._begin_hold(est, now_us, it.param1)
            return
        if cmd == NAV_RETURN_TO_LAUNCH:
            self._rtl = ReturnTask(est, home_ned, self._params, self._limits())
            self._stage = Stage.RETURN
            return
        has_xy = not (it.x == 0 and it.y == 0)
        target = self.item_ned(it, home_ned) if has_xy else (here[0], here[1], NAN)
        if cmd == NAV_TAKEOFF:
            alt_z = target[2] if not math.isnan(target[2]) else here[2]
            tko_z = min(alt_z, home_ned[2] - self._params.get("MIS_TAKEOFF_ALT"))
            self._target = (target[0], target[1], tko_z)
            if here[2] - tko_z > self._params.get("NAV_MC_ALT_RAD"):
                self._start_takeoff(est, tko_z, then_item=False)
            else:  # already high enough: fly to the takeoff position if it has one
                self._start_leg(self._target, est, 0.0)
            return
        if cmd == NAV_LAND:
            self._target = (target[0], target[1], here[2])
            if has_xy and math.hypot(target[0] - here[0], target[1] - here[1]) > self._acc_rad(it):
                self._start_leg(self._target, est, 0.0)
            else:
                self._begin_descent(est)
            return
        if math.isnan(target[2]):
            target = (target[0], target[1], here[2])
        self._target = target
        self._start_leg(target, est, self._end_speed(it, target, est))
        self._schedule_leg(it, now_us)

    def _schedule_leg(self, it: MissionItem, now_us: int) -> None:
        """Give a timed leg its arrival deadline and say at once if it cannot be met."""
        leg_s = self._pending_leg_s
        self._pending_leg_s = NAN
        chain = self._chain_us
        self._chain_us = None
        self._deadline_us = None
        if not (leg_s > 0.0) or it.command != NAV_WAYPOINT or self._leg is None:
            return
        base = chain if chain is not None else now_us
        self._deadline_us = base + round(leg_s * 1e6)
        g = self._params.get
        need_s = min_leg_time_s(self._leg.length_m, g("MPC_XY_VEL_MAX"), g("MPC_ACC_HOR"))
        have_s = (self._deadline_us - now_us) * 1e-6
        if need_s > have_s + 0.5:
            self._outbox.append(StatusText(SEV_WARNING, (
                f"Mission: item {it.seq} needs {need_s:.1f} s, {have_s:.1f} s left: "
                f"arriving late at max speed"
            )))  # fmt: skip

    def _keep_schedule(self, now_us: int) -> None:
        """Re-solve the timed leg's cruise speed from what is left (each outer tick)."""
        leg = self._leg
        if leg is None or self._deadline_us is None:
            return
        g = self._params.get
        e = leg.end_speed_m_s
        a = leg.acc_limit_m_s2
        # arrival counts when the vehicle enters the acceptance radius R, which the braking
        # target covers in (sqrt(e^2 + 2 a R) - e) / a before it reaches the waypoint
        r_acc = self._acc_rad(self.items[self.current_seq])
        last_s = (math.sqrt(e * e + 2.0 * a * r_acc) - e) / a
        time_left_s = (self._deadline_us - now_us) * 1e-6 + last_s
        v = required_cruise_m_s(leg.remaining_m, time_left_s, e, a)
        leg.set_cruise(min(v, g("MPC_XY_VEL_MAX")))

    def _timed_arrival(self, it: MissionItem, now_us: int) -> None:
        deadline = self._deadline_us
        if deadline is None:
            return
        self._deadline_us = None
        self._chain_us = deadline
        late_s = (now_us - deadline) * 1e-6
        self.timing_log.append((it.seq, deadline * 1e-6, now_us * 1e-6))
        if abs(late_s) > 1.0:
            word = "late" if late_s > 0 else "early"
            self._outbox.append(
                StatusText(SEV_WARNING, f"Mission: item {it.seq} {abs(late_s):.1f} s {word}")
            )

    def _start_leg(self, target: Vec3, est: Estimate, end_speed_m_s: float) -> None:
        start = self._prev_wp if self._prev_wp is not None else est.pos_ned_m
        it = self.items[self.current_seq]
        yaw_deg = it.param4 if it.command in (NAV_WAYPOINT, NAV_LOITER_TIME) else NAN
        if math.isfinite(yaw_deg):
            self._yaw = math.radians(yaw_deg)
        else:
            self._yaw = yaw_towards(est.pos_ned_m, target, self._yaw)
        self._leg = LegTracker(start, target, self._limits(), end_speed_m_s, est)
        self._stage = Stage.GOTO

    def _end_speed(self, it: MissionItem, target: Vec3, est: Estimate) -> float:
        """Speed to pass a waypoint with: 0 to stop, up to cruise on a straight line."""
        if it.command != NAV_WAYPOINT or (it.param1 > 0.0) or not it.autocontinue:
            return 0.0
        nxt = None
        for later in self.items[self.current_seq + 1 :]:
            if later.command in NAV_COMMANDS or later.command == DO_JUMP:
                nxt = later
                break
        if nxt is None or nxt.command != NAV_WAYPOINT:
            return 0.0
        start = self._prev_wp if self._prev_wp is not None else est.pos_ned_m
        nxt_pos = self.item_ned(nxt, target)  # only north/east are used
        a = math.atan2(target[1] - start[1], target[0] - start[0])
        b = math.atan2(nxt_pos[1] - target[1], nxt_pos[0] - target[0])
        turn = abs(math.remainder(b - a, 2.0 * math.pi))
        cruise = self._limits().cruise_m_s
        if turn < STRAIGHT_TURN_RAD:
            return cruise
        return cruise * max(0.0, math.cos(turn))

    def _acc_rad(self, it: MissionItem) -> float:
        r = it.param2 if it.command == NAV_WAYPOINT else NAN
        return r if r > 0.0 else self._params.get("NAV_ACC_RAD")

    def _begin_hold(self, est: Estimate, now_us: int, seconds: float) -> None:
        self._chain_us = None  # after a hold the next timed leg counts from its start
        if self._stage not in (Stage.GOTO, Stage.HOLD) or self._leg is None:
            self._hold_pos = stopping_point(est, self._params.get("MPC_ACC_HOR"))
            self._leg = None
        self._until_us = now_us + round(max(seconds, 0.0) * 1e6)
        self._stage = Stage.HOLD

    def _begin_descent(self, est: Estimate) -> None:
        x, y, _ = stopping_point(est, self._params.get("MPC_ACC_HOR"))
        if self._stage is Stage.GOTO:
            x, y = self._target[0], self._target[1]
        self._land = LandDescent(x, y, self._yaw)
        self._stage = Stage.DESCEND

    def _finish(self, est: Estimate) -> None:
        self.state = COMPLETE
        self.current_seq = max(len(self.items) - 1, 0)
        if self._leg is not None and self._stage in (Stage.GOTO, Stage.HOLD):
            self._hold_pos = self._leg.end
        else:
            self._hold_pos = stopping_point(est, self._params.get("MPC_ACC_HOR"))
        self._leg = None
        self._stage = Stage.DONE
        self._outbox.append(StatusText(SEV_INFO, "Mission finished"))

    # ---- per tick -----------------------------------------------------------------------

    @property
    def phase(self) -> FlightPhase:
        if self.state == ACTIVE:
            if self._stage is Stage.TAKEOFF:
                return FlightPhase.TAKEOFF
            if self._stage is Stage.DESCEND:
                return FlightPhase.LANDING
            rtl = self._rtl
            if self._stage is Stage.RETURN and rtl is not None and rtl.phase is ReturnPhase.LAND:
                return FlightPhase.LANDING
        return FlightPhase.IN_AIR

    def _arrived(self, est: Estimate, target: Vec3, acc_rad_m: float) -> bool:
        p = est.pos_ned_m
        if math.hypot(p[0] - target[0], p[1] - target[1]) >= acc_rad_m:
            return False
        return math.isnan(target[2]) or abs(p[2] - target[2]) < self._params.get("NAV_MC_ALT_RAD")

    def update(
        self, est: Estimate, now_us: int, dt_s: float, home_ned: Vec3, landed: bool
    ) -> Setpoint:
        """One tick while in AUTO.MISSION and armed."""
        if self.state != ACTIVE:
            return self._idle_or_hold(est, landed)
        sp = self._tick(est, now_us, dt_s, home_ned, landed)
        self._last_setpoint = sp
        return sp

    def _idle_or_hold(self, est: Estimate, landed: bool) -> Setpoint:
        if landed:
            return Setpoint(ControlMode.IDLE)
        return hold_setpoint(self._hold_pos, self._yaw)

    def _tick(
        self, est: Estimate, now_us: int, dt_s: float, home_ned: Vec3, landed: bool
    ) -> Setpoint:
        stage = self._stage
        it = self.items[self.current_seq] if self.current_seq < len(self.items) else None
        if stage is Stage.TAKEOFF and self._leg is not None:
            leg = self._leg
            sp = leg.step(est, dt_s, self._yaw)
            alt_ok = abs(est.pos_ned_m[2] - leg.end[2]) < self._params.get("NAV_MC_ALT_RAD")
            if leg.finished and alt_ok:
                self._prev_wp = leg.end
                if self._takeoff_then_item:
                    self._enter_item(est, now_us, home_ned)
                elif it is not None:
                    tgt = self._target
                    far = math.hypot(tgt[0] - leg.end[0], tgt[1] - leg.end[1]) > self._acc_rad(it)
                    if far:
                        self._start_leg(tgt, est, 0.0)
                    else:
                        self._reached(self.current_seq)
                        self._advance(est, now_us, home_ned)
            return sp
        if stage is Stage.GOTO and self._leg is not None and it is not None:
            if self._deadline_us is not None:
                self._keep_schedule(now_us)
            sp = self._leg.step(est, dt_s, self._yaw)
            if self._arrived(est, self._target, self._acc_rad(it)):
                self._timed_arrival(it, now_us)
                self._on_arrival(it, est, now_us, home_ned)
            return sp
        if stage is Stage.HOLD:
            sp = (
                self._leg.step(est, dt_s, self._yaw) if self._leg is not None
                else hold_setpoint(self._hold_pos, self._yaw)
            )  # fmt: skip
            if now_us >= self._until_us:
                if self._leg is not None:
                    self._prev_wp = self._leg.end
                self._reached(self.current_seq)
                self._advance(est, now_us, home_ned)
            return sp
        if stage is Stage.LOITER:
            if self._leg is not None:
                return self._leg.step(est, dt_s, self._yaw)
            return hold_setpoint(self._hold_pos, self._yaw)
        if stage is Stage.DESCEND and self._land is not None:
            if landed:
                self._reached(self.current_seq)
                self._prev_wp = None
                self._advance(est, now_us, home_ned)
                return Setpoint(ControlMode.IDLE)
            return self._land.step(est, self._params, home_ned)
        if stage is Stage.RETURN and self._rtl is not None:
            sp = self._rtl.step(est, dt_s, now_us, landed)
            if self._rtl.phase is ReturnPhase.LANDED:
                self._reached(self.current_seq)
                self._prev_wp = None
                self._advance(est, now_us, home_ned)
            return sp
        return self._idle_or_hold(est, landed)

    def _on_arrival(self, it: MissionItem, est: Estimate, now_us: int, home_ned: Vec3) -> None:
        cmd = it.command
        if cmd == NAV_LAND:
            self._begin_descent(est)
            return
        if cmd == NAV_TAKEOFF:
            self._prev_wp = self._target
            self._reached(self.current_seq)
            self._advance(est, now_us, home_ned)
            return
        if cmd == NAV_LOITER_UNLIM or not it.autocontinue:
            self._reached(self.current_seq)
            self._stage = Stage.LOITER
            return
        hold_s = it.param1 if cmd in (NAV_WAYPOINT, NAV_LOITER_TIME) else 0.0
        if hold_s > 0.0:
            self._begin_hold(est, now_us, hold_s)
            return
        self._prev_wp = self._target
        self._reached(self.current_seq)
        self._advance(est, now_us, home_ned)


def _same_item(a: MissionItem, b: MissionItem) -> bool:
    """Equal but for the sequence number (and a DO_JUMP's renumbered target)."""
    jump = a.command == DO_JUMP
    return (a.frame, a.command, a.autocontinue, a.x, a.y, a.z, a.param2, a.param3) == (
        b.frame, b.command, b.autocontinue, b.x, b.y, b.z, b.param2, b.param3
    ) and (jump or (a.param1, a.param4) == (b.param1, b.param4) or
           (_nan_eq(a.param1, b.param1) and _nan_eq(a.param4, b.param4)))  # fmt: skip


def _nan_eq(x: float, y: float) -> bool:
    return x == y or (math.isnan(x) and math.isnan(y))


def _seq_map(
    flown: tuple[MissionItem, ...], uploaded: tuple[MissionItem, ...] | None
) -> tuple[tuple[int, ...] | None, frozenset[int]]:
    """Uploaded sequence number of each flown item, and the indices of inserted ones (they
    show as the uploaded item they lead to). The uploaded plan is a subsequence of the
    flown one."""
    if uploaded is None:
        return None, frozenset()
    shown: list[int] = []
    inserted: set[int] = set()
    j = 0
    for i, it in enumerate(flown):
        if j < len(uploaded) and _same_item(it, uploaded[j]):
            shown.append(uploaded[j].seq)
            j += 1
        else:
            shown.append(uploaded[min(j, len(uploaded) - 1)].seq if uploaded else 0)
            inserted.add(i)
    if j != len(uploaded):
        raise ValueError("set_plan: the uploaded plan is not a subsequence of the flown one")
    return tuple(shown), frozenset(inserted)


__all__ = [
    "ACTIVE",
    "COMPLETE",
    "NOT_STARTED",
    "NO_MISSION",
    "PAUSED",
    "FlightPhase",
    "MissionExecutor",
    "Stage",
    "plan_id",
]

"""Setpoint generators of the auto modes: straight legs, hold, land descent, orbit, return.

Each task turns the estimate into one :class:`Setpoint` per tick. Motion between points is a
moving target ("carrot") on the straight line between them, advanced at the cruise speed with
an acceleration limit and braking before a stop, and carrying velocity and acceleration
feedforward; the position loop then only corrects small errors, which keeps the cross-track
error small (PX4's auto trajectory does the same job with jerk-limited curves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Final

from autopilot.lib.geodesy import wrap_pi
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.params.registry import ParamStore

Vec3 = tuple[float, float, float]
NAN: Final = math.nan
VERTICAL_ACC_M_S2: Final = 2.0  # acceleration of vertical trajectories (takeoff, descents)
MIN_YAW_TRAVEL_M: Final = 1.0  # shorter moves keep the heading instead of facing the target
ORBIT_CAPTURE_M: Final = 2.0  # closer than this to the circle: start circling without an approach


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """Speeds and accelerations of auto trajectories (m/s, m/s^2)."""

    cruise_m_s: float
    acc_m_s2: float
    up_m_s: float
    down_m_s: float

    @staticmethod
    def from_params(params: ParamStore, cruise_m_s: float = NAN) -> MotionLimits:
        """Cruise from MPC_XY_CRUISE unless a DO_CHANGE_SPEED override is given."""
        g = params.get
        cruise = cruise_m_s if cruise_m_s > 0.0 else g("MPC_XY_CRUISE")
        return MotionLimits(
            cruise_m_s=min(cruise, g("MPC_XY_VEL_MAX")),
            acc_m_s2=g("MPC_ACC_HOR"),
            up_m_s=g("MPC_Z_VEL_MAX_UP"),
            down_m_s=g("MPC_Z_VEL_MAX_DN"),
        )

    def with_climb(self, up_m_s: float) -> MotionLimits:
        return MotionLimits(self.cruise_m_s, self.acc_m_s2, up_m_s, self.down_m_s)


def stopping_point(est: Estimate, acc_m_s2: float) -> Vec3:
    """Where the vehicle comes to rest braking at ``acc_m_s2`` (hold targets, no overshoot)."""
    x, y, z = est.pos_ned_m
    vn, ve, vd = est.vel_ned_m_s
    a = max(acc_m_s2, 0.1)
    k = math.hypot(vn, ve) / (2.0 * a)  # distance v^2/(2a) along v = v * |v| / (2a)
    kz = abs(vd) / (2.0 * VERTICAL_ACC_M_S2)
    return (x + vn * k, y + ve * k, z + vd * kz)


def yaw_towards(frm: Vec3, to: Vec3, fallback_rad: float) -> float:
    """Heading from ``frm`` to ``to``, or ``fallback_rad`` when they are close horizontally."""
    dn = to[0] - frm[0]
    de = to[1] - frm[1]
    if math.hypot(dn, de) < MIN_YAW_TRAVEL_M:
        return fallback_rad
    return math.atan2(de, dn)


def hold_setpoint(pos: Vec3, yaw_rad: float) -> Setpoint:
    return Setpoint(
        ControlMode.POSITION, pos_ned_m=pos, vel_ned_m_s=(0.0, 0.0, 0.0), yaw_rad=yaw_rad
    )


def height_above_m(est: Estimate, home_ned: Vec3) -> float:
    return home_ned[2] - est.pos_ned_m[2]


class LegTracker:
    """A target moving along the segment ``start`` -> ``end`` at the leg's speed limit.

    It starts where the vehicle projects onto the leg with the vehicle's along-track speed
    (no jump when a leg is entered in motion), accelerates at the limit, and brakes so that
    it passes ``end`` at ``end_speed_m_s`` (0: stop there). It never runs more than a short
    lead ahead of the vehicle, so a vehicle held back (wind, saturation) is not abandoned.
    """

    __slots__ = ("_acc", "_ds", "_end_speed", "_len", "_s", "_sdot", "_u", "_vmax", "_vz_lim",
                 "end", "start")  # fmt: skip

    def __init__(
        self, start: Vec3, end: Vec3, limits: MotionLimits, end_speed_m_s: float, est: Estimate
    ) -> None:
        self.start = start
        self.end = end
        d = (end[0] - start[0], end[1] - start[1], end[2] - start[2])
        length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        self._len = length
        if length < 1e-6:  # nothing to fly: arrived
            self._len = 0.0
            self._u: Vec3 = (0.0, 0.0, 0.0)
            self._vmax = 0.0
            self._acc = 1.0
            self._vz_lim = math.inf
        else:
            u = (d[0] / length, d[1] / length, d[2] / length)
            self._u = u
            uh = math.hypot(u[0], u[1])
            uz = abs(u[2])
            vz_lim = limits.up_m_s if u[2] < 0.0 else limits.down_m_s
            self._vz_lim = vz_lim
            vmax = math.inf
            amax = math.inf
            if uh > 1e-9:
                vmax = limits.cruise_m_s / uh
                amax = limits.acc_m_s2 / uh
            if uz > 1e-9:
                vmax = min(vmax, vz_lim / uz)
                amax = min(amax, VERTICAL_ACC_M_S2 / uz)
            self._vmax = vmax
            self._acc = amax
        self._end_speed = max(0.0, min(end_speed_m_s, self._vmax))
        s_v, v_along = self._project(est)
        self._s = s_v
        self._sdot = max(0.0, min(v_along, self._vmax))
        self._ds = 0.0

    def _project(self, est: Estimate) -> tuple[float, float]:
        p = est.pos_ned_m
        v = est.vel_ned_m_s
        u = self._u
        s = (
            (p[0] - self.start[0]) * u[0]
            + (p[1] - self.start[1]) * u[1]
            + (p[2] - self.start[2]) * u[2]
        )
        return max(0.0, min(s, self._len)), v[0] * u[0] + v[1] * u[1] + v[2] * u[2]

    @property
    def length_m(self) -> float:
        return self._len

    @property
    def remaining_m(self) -> float:
        """Distance the moving target still has to go along the leg."""
        return self._len - self._s

    @property
    def end_speed_m_s(self) -> float:
        return self._end_speed

    @property
    def acc_limit_m_s2(self) -> float:
        """The along-track acceleration limit."""
        return self._acc

    def set_cruise(self, cruise_m_s: float) -> None:
        """Change the leg's horizontal speed limit in flight (4-D timing adapts it per tick);
        the vertical speed limit still applies. The end speed is capped by the new limit."""
        u = self._u
        uh = math.hypot(u[0], u[1])
        uz = abs(u[2])
        vmax = cruise_m_s / uh if uh > 1e-9 else math.inf
        if uz > 1e-9:
            vmax = min(vmax, self._vz_lim / uz)
        if self._len > 0.0:
            self._vmax = max(vmax, 0.0)

    @property
    def finished(self) -> bool:
        """The target has arrived at ``end``."""
        return self._s >= self._len

    @property
    def target_speed_m_s(self) -> float:
        return self._sdot

    def step(self, est: Estimate, dt_s: float, yaw_rad: float) -> Setpoint:
        """Advance the target by ``dt_s`` and return the setpoint at it."""
        u = self._u
        sdot = self._sdot
        acc = 0.0
        if self._s < self._len and dt_s > 0.0:
            remaining = self._len - self._s
            # fastest speed v' this step that can still brake to end_speed after moving v' dt:
            # v'^2 <= e^2 + 2 a (r - v' dt)  =>  v' <= -a dt + sqrt((a dt)^2 + e^2 + 2 a r)
            a_dt = self._acc * dt_s
            e2 = self._end_speed * self._end_speed
            v_brake = -a_dt + math.sqrt(a_dt * a_dt + e2 + 2.0 * self._acc * remaining)
            v_goal = min(self._vmax, v_brake)
            dv = max(-self._acc * dt_s, min(self._acc * dt_s, v_goal - sdot))
            new_sdot = max(0.0, sdot + dv)
            s = self._s + 0.5 * (sdot + new_sdot) * dt_s
            s_v, v_along = self._project(est)
            lead = max(2.0, 1.0 * self._vmax)
            if s > s_v + lead:  # the vehicle is held back: wait for it
                s = max(self._s, s_v + lead)
                new_sdot = min(new_sdot, max(v_along, 0.0))
            if s >= self._len:
                s = self._len
                new_sdot = self._end_speed
            acc = (new_sdot - sdot) / dt_s
            self._s = s
            sdot = new_sdot
            self._sdot = sdot
        if self._s >= self._len:
            sdot = self._end_speed
            acc = 0.0
        s = self._s
        st = self.start
        pos = self.end if s >= self._len else (st[0] + u[0] * s, st[1] + u[1] * s, st[2] + u[2] * s)
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=pos,
            vel_ned_m_s=(u[0] * sdot, u[1] * sdot, u[2] * sdot),
            acc_ned_m_s2=(u[0] * acc, u[1] * acc, u[2] * acc),
            yaw_rad=yaw_rad,
        )


def land_descent_rate_m_s(params: ParamStore, height_m: float) -> float:
    """PX4's landing speed profile: fast above MPC_LAND_ALT1, MPC_LAND_SPEED below ALT2."""
    slow = params.get("MPC_LAND_SPEED")
    fast = max(params.get("MPC_Z_VEL_MAX_DN"), slow)
    alt1 = params.get("MPC_LAND_ALT1")
    alt2 = min(params.get("MPC_LAND_ALT2"), alt1)
    if height_m <= alt2:
        return slow
    if height_m >= alt1 or alt1 <= alt2:
        return fast
    return slow + (fast - slow) * (height_m - alt2) / (alt1 - alt2)


class LandDescent:
    """Descend at the landing speed profile over a fixed horizontal point.

    Without a local position there is no point to hold: :meth:`step` then flies PX4's
    Descend (FlightTaskDescend) as far as this cascade can: MPC_LAND_SPEED down, no
    horizontal position target. PX4 commands zero tilt; the cascade here always closes the
    horizontal velocity loop, so it brakes on the dead-reckoned velocity instead.
    """

    __slots__ = ("_e", "_n", "yaw_rad")

    def __init__(self, north_m: float, east_m: float, yaw_rad: float) -> None:
        self._n = north_m
        self._e = east_m
        self.yaw_rad = yaw_rad

    def descend(self, params: ParamStore) -> Setpoint:
        """No position: descend level (zero horizontal acceleration, as PX4's
        FlightTaskDescend). Holding a dead-reckoned velocity at zero would turn the
        estimate's growing tilt error into a growing acceleration and fly the vehicle away."""
        vz = params.get("MPC_LAND_SPEED")
        return Setpoint(
            ControlMode.VELOCITY,
            vel_ned_m_s=(NAN, NAN, vz),
            acc_ned_m_s2=(0.0, 0.0, NAN),
            yaw_rad=self.yaw_rad,
            max_descent_m_s=vz,
        )

    def step(self, est: Estimate, params: ParamStore, home_ned: Vec3) -> Setpoint:
        if not est.local_position_valid:
            self._n = NAN  # re-anchor where the position comes back, never fly back
            return self.descend(params)
        if self._n != self._n:
            self._n, self._e = est.pos_ned_m[0], est.pos_ned_m[1]
        vz = land_descent_rate_m_s(params, height_above_m(est, home_ned))
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(self._n, self._e, NAN),
            vel_ned_m_s=(0.0, 0.0, vz),
            yaw_rad=self.yaw_rad,
            max_descent_m_s=vz,
        )


class OrbitYaw(Enum):
    """ORBIT_YAW_BEHAVIOUR."""

    FRONT_TO_CENTER = 0
    HOLD_INITIAL_HEADING = 1
    UNCONTROLLED = 2
    FRONT_TANGENT = 3
    RC_CONTROLLED = 4


class OrbitTask:
    """Circle ``center`` at ``radius_m`` (> 0 clockwise seen from above) and altitude ``z``.

    Far from the circle, first fly a straight leg to its nearest point; on the circle the
    target angle advances at v / r with the speed ramped at the acceleration limit and
    limited so the centripetal acceleration v^2 / r stays within it.
    """

    __slots__ = (
        "_approach", "_dir", "_initial_yaw", "_limits", "_radius", "_speed", "_theta",
        "_v", "_yaw_mode", "center", "z_m",
    )  # fmt: skip

    def __init__(
        self,
        center_ne: tuple[float, float],
        z_m: float,
        radius_m: float,
        speed_m_s: float,
        yaw_mode: OrbitYaw,
        limits: MotionLimits,
        est: Estimate,
    ) -> None:
        self.center = center_ne
        self.z_m = z_m
        self._dir = 1.0 if radius_m >= 0.0 else -1.0
        self._radius = max(abs(radius_m), 1.0)
        self._limits = limits
        self._yaw_mode = yaw_mode
        self._initial_yaw = est.yaw_rad
        self._v = 0.0
        self._speed = 0.0
        self._approach: LegTracker | None = None
        self._theta = 0.0
        self.set_speed(speed_m_s)
        self._enter(est)

    def set_speed(self, speed_m_s: float) -> None:
        v_cent = math.sqrt(self._limits.acc_m_s2 * self._radius)
        self._speed = min(abs(speed_m_s), self._limits.cruise_m_s * 4.0, v_cent)

    @property
    def radius_m(self) -> float:
        return self._radius

    @property
    def speed_m_s(self) -> float:
        return self._speed

    @property
    def circling(self) -> bool:
        return self._approach is None

    def _enter(self, est: Estimate) -> None:
        x, y, z = est.pos_ned_m
        dn = x - self.center[0]
        de = y - self.center[1]
        dist = math.hypot(dn, de)
        self._theta = math.atan2(de, dn) if dist > 1e-3 else 0.0
        entry = (
            self.center[0] + self._radius * math.cos(self._theta),
            self.center[1] + self._radius * math.sin(self._theta),
            self.z_m,
        )
        far = abs(dist - self._radius) > ORBIT_CAPTURE_M or abs(z - self.z_m) > ORBIT_CAPTURE_M
        self._approach = LegTracker(est.pos_ned_m, entry, self._limits, 0.0, est) if far else None

    def _yaw(self, pos: Vec3, theta: float) -> float:
        m = self._yaw_mode
        if m is OrbitYaw.FRONT_TO_CENTER:
            return wrap_pi(theta + math.pi)
        if m is OrbitYaw.FRONT_TANGENT:
            return wrap_pi(theta + self._dir * 0.5 * math.pi)
        if m is OrbitYaw.UNCONTROLLED:
            return NAN
        return self._initial_yaw

    def step(self, est: Estimate, dt_s: float) -> Setpoint:
        if self._approach is not None:
            leg = self._approach
            sp = leg.step(est, dt_s, self._yaw(est.pos_ned_m, self._theta))
            if leg.finished and math.dist(est.pos_ned_m, leg.end) < ORBIT_CAPTURE_M:
                self._approach = None
                self._v = 0.0
            return sp
        a = self._limits.acc_m_s2
        self._v += max(-a * dt_s, min(a * dt_s, self._speed - self._v))
        r = self._radius
        self._theta = wrap_pi(self._theta + self._dir * self._v / r * dt_s)
        c = math.cos(self._theta)
        s = math.sin(self._theta)
        v = self._dir * self._v
        pos = (self.center[0] + r * c, self.center[1] + r * s, self.z_m)
        a_c = self._v * self._v / r
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=pos,
            vel_ned_m_s=(-v * s, v * c, 0.0),
            acc_ned_m_s2=(-a_c * c, -a_c * s, 0.0),
            yaw_rad=self._yaw(pos, self._theta),
        )


class ReturnPhase(Enum):
    CLIMB = 1
    RETURN = 2
    DESCEND = 3
    LOITER = 4
    LAND = 5
    LANDED = 6


class ReturnTask:
    """PX4's multicopter return: climb, fly home, descend, wait, land.

    Climb to RTL_RETURN_ALT above home unless already higher (or within RTL_MIN_DIST of
    home: return at the current height), fly home at cruise speed, descend to
    RTL_DESCEND_ALT, loiter RTL_LAND_DELAY (-1: for ever), then land.
    """

    __slots__ = (
        "_descend_h", "_home", "_land", "_leg", "_limits", "_loiter_until_us", "_params",
        "_return_h", "_yaw", "phase",
    )  # fmt: skip

    def __init__(
        self, est: Estimate, home_ned: Vec3, params: ParamStore, limits: MotionLimits
    ) -> None:
        self._home = home_ned
        self._params = params
        self._limits = limits
        self._yaw = est.yaw_rad
        h = height_above_m(est, home_ned)
        x, y, _ = est.pos_ned_m
        dist = math.hypot(x - home_ned[0], y - home_ned[1])
        if dist < params.get("RTL_MIN_DIST"):
            self._return_h = h
        else:
            self._return_h = max(h, params.get("RTL_RETURN_ALT"))
        self._descend_h = min(self._return_h, params.get("RTL_DESCEND_ALT"))
        self._loiter_until_us = -1
        self._land: LandDescent | None = None
        stop = stopping_point(est, limits.acc_m_s2)
        top = (stop[0], stop[1], home_ned[2] - self._return_h)
        self.phase = ReturnPhase.CLIMB
        self._leg = LegTracker(est.pos_ned_m, top, limits, 0.0, est)

    @property
    def return_height_m(self) -> float:
        return self._return_h

    def step(self, est: Estimate, dt_s: float, now_us: int, landed: bool) -> Setpoint:
        home = self._home
        if self.phase is ReturnPhase.CLIMB and self._arrived(est):
            self.phase = ReturnPhase.RETURN
            start = self._leg.end
            target = (home[0], home[1], home[2] - self._return_h)
            self._yaw = yaw_towards(start, target, est.yaw_rad)
            self._leg = LegTracker(start, target, self._limits, 0.0, est)
        if self.phase is ReturnPhase.RETURN and self._arrived(est):
            self.phase = ReturnPhase.DESCEND
            start = self._leg.end
            self._leg = LegTracker(
                start, (home[0], home[1], home[2] - self._descend_h), self._limits, 0.0, est
            )
        if self.phase is ReturnPhase.DESCEND and self._arrived(est):
            self.phase = ReturnPhase.LOITER
            delay_s = self._params.get("RTL_LAND_DELAY")
            self._loiter_until_us = -1 if delay_s < 0.0 else now_us + round(delay_s * 1e6)
        if (
            self.phase is ReturnPhase.LOITER
            and self._loiter_until_us >= 0
            and now_us >= self._loiter_until_us
        ):
            self.phase = ReturnPhase.LAND
            self._land = LandDescent(home[0], home[1], self._yaw)
        if self.phase is ReturnPhase.LAND and landed:
            self.phase = ReturnPhase.LANDED
        if self.phase is ReturnPhase.LAND and self._land is not None:
            return self._land.step(est, self._params, home)
        if self.phase is ReturnPhase.LANDED:
            return Setpoint(ControlMode.IDLE)
        return self._leg.step(est, dt_s, self._yaw)

    def _arrived(self, est: Estimate) -> bool:
        leg = self._leg
        if not leg.finished:
            return False
        end = leg.end
        p = est.pos_ned_m
        acc_rad = self._params.get("NAV_ACC_RAD")
        alt_rad = self._params.get("NAV_MC_ALT_RAD")
        return math.hypot(p[0] - end[0], p[1] - end[1]) < acc_rad and abs(p[2] - end[2]) < alt_rad

"""Stick modes from MANUAL_CONTROL: Position, Altitude, Stabilized/Manual and Acro.

MANUAL_CONTROL carries x = pitch (forward +), y = roll (right +), r = yaw (-1000..1000) and
z = throttle (0..1000, 500 = centre for the climb-rate modes). As PX4: Position mode flies
horizontal and vertical velocities from the sticks and holds position and altitude when they
are centred; Altitude mode does the same vertically but only zeroes the horizontal velocity
(no position lock; a stand-in for PX4's level-attitude drift); Stabilized maps the sticks to
tilt and the throttle to thrust; Acro maps them to body rates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

from autopilot.commander.px4_modes import FlightMode
from autopilot.lib.geodesy import wrap_pi
from autopilot.lib.rotation import quat_from_euler
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint
from autopilot.navigation.flight_tasks import VERTICAL_ACC_M_S2, stopping_point
from autopilot.params.registry import ParamStore

NAN: Final = math.nan
STICK_DEADZONE: Final = 0.1  # PX4 MPC_HOLD_DZ: centred sticks inside this hold position
LANDED_THROTTLE: Final = 0.1  # on the ground, stick modes idle below this throttle
ACRO_RATE_MAX_RAD_S: Final = math.radians(220.0)


@dataclass(frozen=True, slots=True)
class Sticks:
    """Normalised sticks: pitch/roll/yaw in -1..1, throttle in 0..1."""

    pitch: float = 0.0
    roll: float = 0.0
    throttle: float = 0.5
    yaw: float = 0.0


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


class ManualInput:
    """The latest MANUAL_CONTROL and when it arrived."""

    __slots__ = ("last_us", "sticks")

    def __init__(self) -> None:
        self.last_us = -1
        self.sticks = Sticks()

    def fresh(self, now_us: int, timeout_s: float) -> bool:
        return self.last_us >= 0 and now_us - self.last_us <= timeout_s * 1e6

    def on_message(self, msg: Any, now_us: int) -> bool:
        try:
            vals = (float(msg.x), float(msg.y), float(msg.z), float(msg.r))
        except (AttributeError, TypeError, ValueError):
            return False
        if not all(math.isfinite(v) for v in vals):
            return False
        x, y, z, r = vals
        self.sticks = Sticks(
            pitch=_clamp(x / 1000.0, -1.0, 1.0),
            roll=_clamp(y / 1000.0, -1.0, 1.0),
            throttle=_clamp(z / 1000.0, 0.0, 1.0),
            yaw=_clamp(r / 1000.0, -1.0, 1.0),
        )
        self.last_us = now_us
        return True


class StickTask:
    """One stick mode; keeps the position/altitude/heading locks of centred sticks."""

    __slots__ = ("_alt_lock", "_mode", "_params", "_xy_lock", "_yaw_sp")

    def __init__(self, mode: FlightMode, params: ParamStore, est: Estimate) -> None:
        self._mode = mode
        self._params = params
        self._xy_lock: tuple[float, float] | None = None
        self._alt_lock: float | None = None
        self._yaw_sp = est.yaw_rad

    def step(self, sticks: Sticks, est: Estimate, dt_s: float, landed: bool) -> Setpoint:
        mode = self._mode
        if mode in (FlightMode.POSCTL, FlightMode.ALTCTL):
            return self._climb_rate_mode(sticks, est, dt_s, landed, mode is FlightMode.POSCTL)
        if landed and sticks.throttle < LANDED_THROTTLE:
            self._yaw_sp = est.yaw_rad
            return Setpoint(ControlMode.IDLE)
        if mode is FlightMode.ACRO:
            return Setpoint(
                ControlMode.RATES,
                rates_body_rad_s=(
                    sticks.roll * ACRO_RATE_MAX_RAD_S,
                    -sticks.pitch * ACRO_RATE_MAX_RAD_S,
                    sticks.yaw * ACRO_RATE_MAX_RAD_S,
                ),
                thrust=sticks.throttle,
            )
        tilt = math.radians(self._params.get("MPC_MAN_TILT_MAX"))
        yaw_rate = sticks.yaw * math.radians(self._params.get("MPC_MAN_Y_MAX"))
        self._yaw_sp = wrap_pi(self._yaw_sp + yaw_rate * dt_s)
        roll = sticks.roll * tilt
        pitch = -sticks.pitch * tilt  # stick forward: nose down
        return Setpoint(
            ControlMode.ATTITUDE,
            quat_wxyz=quat_from_euler(roll, pitch, self._yaw_sp),
            rates_body_rad_s=(0.0, 0.0, yaw_rate),
            thrust=sticks.throttle,
            yaw_rad=self._yaw_sp,
        )

    def _climb_rate_mode(
        self, sticks: Sticks, est: Estimate, dt_s: float, landed: bool, lock_xy: bool
    ) -> Setpoint:
        p = self._params
        z = est.pos_ned_m[2]
        climb = 2.0 * (sticks.throttle - 0.5)  # -1 (full down) .. 1 (full up)
        if landed and climb <= STICK_DEADZONE:
            self._xy_lock = None
            self._alt_lock = None
            self._yaw_sp = est.yaw_rad
            return Setpoint(ControlMode.IDLE)
        # vertical: climb rate, or hold the altitude where the stick was centred
        if abs(climb) < STICK_DEADZONE:
            if self._alt_lock is None:
                vd = est.vel_ned_m_s[2]
                self._alt_lock = z + vd * abs(vd) / (2.0 * VERTICAL_ACC_M_S2)
            pz, vz = self._alt_lock, 0.0
        else:
            self._alt_lock = None
            up = p.get("MPC_Z_VEL_MAX_UP")
            dn = p.get("MPC_Z_VEL_MAX_DN")
            pz, vz = NAN, -climb * (up if climb > 0.0 else dn)
        # horizontal: body-frame velocity from the sticks, or hold where they were centred
        fwd, right = sticks.pitch, sticks.roll
        if math.hypot(fwd, right) < STICK_DEADZONE:
            if lock_xy:
                if self._xy_lock is None:
                    sx, sy, _ = stopping_point(est, p.get("MPC_ACC_HOR"))
                    self._xy_lock = (sx, sy)
                px, py = self._xy_lock
            else:
                px = py = NAN
            vn = ve = 0.0
        else:
            self._xy_lock = None
            vmax = p.get("MPC_VEL_MANUAL")
            c, s = math.cos(est.yaw_rad), math.sin(est.yaw_rad)
            vn = (c * fwd - s * right) * vmax
            ve = (s * fwd + c * right) * vmax
            px = py = NAN
        # heading: yaw rate from the stick, or hold
        if abs(sticks.yaw) < STICK_DEADZONE:
            yaw, yaw_rate = self._yaw_sp, NAN
        else:
            yaw_rate = sticks.yaw * math.radians(p.get("MPC_MAN_Y_MAX"))
            self._yaw_sp = wrap_pi(est.yaw_rad + yaw_rate * dt_s)
            yaw = NAN
        return Setpoint(
            ControlMode.POSITION,
            pos_ned_m=(px, py, pz),
            vel_ned_m_s=(vn, ve, vz),
            yaw_rad=yaw,
            yaw_rate_rad_s=yaw_rate,
        )

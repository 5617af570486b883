"""Offboard setpoints from MAVLink: decode, resolve frames and type_mask, keep the latest.

SET_POSITION_TARGET_LOCAL_NED, SET_POSITION_TARGET_GLOBAL_INT and SET_ATTITUDE_TARGET
become one :class:`Setpoint` in the local NED frame. Body frames are rotated by the yaw at
the time of receipt (as PX4 does; clients stream at ~20 Hz). A message that cannot be used
(unknown frame, non-finite numbers, zero quaternion) is counted and dropped, never raised.
"""

from __future__ import annotations

import math
from typing import Any, Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint

Vec3 = tuple[float, float, float]
NAN: Final = math.nan

# MAV_FRAME
FRAME_GLOBAL: Final = 0
FRAME_LOCAL_NED: Final = 1
FRAME_GLOBAL_RELATIVE_ALT: Final = 3
FRAME_LOCAL_OFFSET_NED: Final = 7
FRAME_BODY_NED: Final = 8
FRAME_BODY_OFFSET_NED: Final = 9
FRAME_GLOBAL_TERRAIN_ALT: Final = 10
FRAME_GLOBAL_INT: Final = 5
FRAME_GLOBAL_RELATIVE_ALT_INT: Final = 6
FRAME_GLOBAL_TERRAIN_ALT_INT: Final = 11

# POSITION_TARGET_TYPEMASK
PT_X_IGNORE: Final = 1
PT_Y_IGNORE: Final = 2
PT_Z_IGNORE: Final = 4
PT_VX_IGNORE: Final = 8
PT_VY_IGNORE: Final = 16
PT_VZ_IGNORE: Final = 32
PT_AX_IGNORE: Final = 64
PT_AY_IGNORE: Final = 128
PT_AZ_IGNORE: Final = 256
PT_YAW_IGNORE: Final = 1024
PT_YAW_RATE_IGNORE: Final = 2048

# ATTITUDE_TARGET_TYPEMASK
AT_ROLL_RATE_IGNORE: Final = 1
AT_PITCH_RATE_IGNORE: Final = 2
AT_YAW_RATE_IGNORE: Final = 4
AT_THROTTLE_IGNORE: Final = 64
AT_ATTITUDE_IGNORE: Final = 128

_LOCAL_FRAMES = frozenset({FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED,
                           FRAME_BODY_OFFSET_NED})  # fmt: skip
_AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
_RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT,
                              FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT})  # fmt: skip


def _masked(value: object, ignore: bool) -> float:
    if ignore:
        return NAN
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return NAN
    return v


def _rotate_yaw(v: Vec3, yaw_rad: float) -> Vec3:
    """Body-horizontal (forward, right, down) to NED by the heading."""
    c = math.cos(yaw_rad)
    s = math.sin(yaw_rad)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _all_nan(v: Vec3) -> bool:
    return math.isnan(v[0]) and math.isnan(v[1]) and math.isnan(v[2])


def _finite_or_nan(vals: tuple[float, ...]) -> bool:
    """True when no value is infinite (NaN means ignored and is fine)."""
    return not any(math.isinf(x) for x in vals)


class OffboardInput:
    """The latest offboard setpoint and when it arrived."""

    __slots__ = ("_origin", "last_us", "received", "rejected", "setpoint")

    def __init__(self, origin: GeoOrigin) -> None:
        self._origin = origin
        self.last_us = -1
        self.setpoint: Setpoint | None = None
        self.received = 0
        self.rejected = 0

    def fresh(self, now_us: int, timeout_s: float) -> bool:
        """A setpoint arrived within ``timeout_s``."""
        return self.last_us >= 0 and now_us - self.last_us <= timeout_s * 1e6

    def needs_position(self) -> bool:
        """The current setpoint needs a local position estimate (position or velocity)."""
        sp = self.setpoint
        return sp is not None and sp.mode in (ControlMode.POSITION, ControlMode.VELOCITY)

    def on_message(self, msg: object, est: Estimate, now_us: int, home_ned: Vec3) -> bool:
        """Take a setpoint message; False when it is not one or cannot be used."""
        get_type = getattr(msg, "get_type", None)
        kind = get_type() if callable(get_type) else None
        try:
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                sp = self._local(msg, est)
            elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
                sp = self._global(msg, est, home_ned)
            elif kind == "SET_ATTITUDE_TARGET":
                sp = self._attitude(msg)
            else:
                return False
        except (AttributeError, TypeError, ValueError, IndexError):
            sp = None
        if sp is None:
            self.rejected += 1
            return False
        self.setpoint = sp
        self.last_us = now_us
        self.received += 1
        return True

    # ---- decoders ---------------------------------------------------------------------

    def _yaw(self, m: Any, mask: int, est: Estimate) -> tuple[float, float]:
        yaw = _masked(getattr(m, "yaw", NAN), bool(mask & PT_YAW_IGNORE))
        rate = _masked(getattr(m, "yaw_rate", NAN), bool(mask & PT_YAW_RATE_IGNORE))
        if math.isnan(yaw) and math.isnan(rate):
            prev = self.setpoint
            yaw = prev.yaw_rad if prev is not None and not math.isnan(prev.yaw_rad) else est.yaw_rad
        return yaw, rate

    @staticmethod
    def _vel_acc(m: Any, mask: int) -> tuple[Vec3, Vec3]:
        vel = (
            _masked(m.vx, bool(mask & PT_VX_IGNORE)),
            _masked(m.vy, bool(mask & PT_VY_IGNORE)),
            _masked(m.vz, bool(mask & PT_VZ_IGNORE)),
        )
        acc = (
            _masked(m.afx, bool(mask & PT_AX_IGNORE)),
            _masked(m.afy, bool(mask & PT_AY_IGNORE)),
            _masked(m.afz, bool(mask & PT_AZ_IGNORE)),
        )
        return vel, acc

    def _local(self, m: Any, est: Estimate) -> Setpoint | None:
        frame = int(m.coordinate_frame)
        if frame not in _LOCAL_FRAMES:
            return None
        mask = int(m.type_mask)
        pos = (
            _masked(m.x, bool(mask & PT_X_IGNORE)),
            _masked(m.y, bool(mask & PT_Y_IGNORE)),
            _masked(m.z, bool(mask & PT_Z_IGNORE)),
        )
        vel, acc = self._vel_acc(m, mask)
        if not _finite_or_nan(pos + vel + acc):
            return None
        here = est.pos_ned_m
        if frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
            vel = _rotate_yaw(vel, est.yaw_rad)
            acc = _rotate_yaw(acc, est.yaw_rad)
        if frame == FRAME_BODY_OFFSET_NED:
            off = _rotate_yaw(pos, est.yaw_rad)
            pos = (here[0] + off[0], here[1] + off[1], here[2] + off[2])
        elif frame == FRAME_LOCAL_OFFSET_NED:
            pos = (here[0] + pos[0], here[1] + pos[1], here[2] + pos[2])
        yaw, rate = self._yaw(m, mask, est)
        return self._compose(pos, vel, acc, yaw, rate, est)

    def _global(self, m: Any, est: Estimate, home_ned: Vec3) -> Setpoint | None:
        frame = int(m.coordinate_frame)
        if frame not in _AMSL_FRAMES and frame not in _RELATIVE_FRAMES:
            return None
        mask = int(m.type_mask)
        lat = _masked(m.lat_int, bool(mask & PT_X_IGNORE)) * 1e-7
        lon = _masked(m.lon_int, bool(mask & PT_Y_IGNORE)) * 1e-7
        alt = _masked(m.alt, bool(mask & PT_Z_IGNORE))
        vel, acc = self._vel_acc(m, mask)
        if not _finite_or_nan((lat, lon, alt, *vel, *acc)):
            return None
        if math.isnan(lat) or math.isnan(lon):
            n = e = NAN
        else:
            n, e, _ = self._origin.to_ned(lat, lon, self._origin.alt_m)
        if math.isnan(alt):
            d = NAN
        elif frame in _AMSL_FRAMES:
            d = self._origin.alt_m - alt
        else:
            d = home_ned[2] - alt
        yaw, rate = self._yaw(m, mask, est)
        return self._compose((n, e, d), vel, acc, yaw, rate, est)

    @staticmethod
    def _compose(
        pos: Vec3, vel: Vec3, acc: Vec3, yaw: float, rate: float, est: Estimate
    ) -> Setpoint:
        if _all_nan(pos) and _all_nan(vel) and _all_nan(acc):
            return Setpoint(
                ControlMode.POSITION, pos_ned_m=est.pos_ned_m, yaw_rad=yaw, yaw_rate_rad_s=rate
            )
        if _all_nan(pos) and not _all_nan(vel):
            return Setpoint(
                ControlMode.VELOCITY, vel_ned_m_s=vel, acc_ned_m_s2=acc, yaw_rad=yaw,
                yaw_rate_rad_s=rate,
            )  # fmt: skip
        return Setpoint(
            ControlMode.POSITION, pos_ned_m=pos, vel_ned_m_s=vel, acc_ned_m_s2=acc, yaw_rad=yaw,
            yaw_rate_rad_s=rate,
        )  # fmt: skip

    def _attitude(self, m: Any) -> Setpoint | None:
        mask = int(m.type_mask)
        rates = (
            0.0 if mask & AT_ROLL_RATE_IGNORE else float(m.body_roll_rate),
            0.0 if mask & AT_PITCH_RATE_IGNORE else float(m.body_pitch_rate),
            0.0 if mask & AT_YAW_RATE_IGNORE else float(m.body_yaw_rate),
        )
        prev = self.setpoint
        if mask & AT_THROTTLE_IGNORE:
            thrust = prev.thrust if prev is not None else 0.0
        else:
            thrust = float(m.thrust)
        if not all(math.isfinite(x) for x in (*rates, thrust)):
            return None
        thrust = max(0.0, min(1.0, thrust))
        if mask & AT_ATTITUDE_IGNORE:
            return Setpoint(ControlMode.RATES, rates_body_rad_s=rates, thrust=thrust)
        q = tuple(float(x) for x in m.q)
        norm = math.sqrt(sum(x * x for x in q)) if len(q) == 4 else 0.0
        if not math.isfinite(norm) or norm < 1e-6:
            return None
        quat = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
        return Setpoint(ControlMode.ATTITUDE, quat_wxyz=quat, rates_body_rad_s=rates, thrust=thrust)

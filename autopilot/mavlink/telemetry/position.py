"""Where the stack believes it is: GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ODOMETRY,
ALTITUDE, VFR_HUD, HOME_POSITION — all from the estimate (and the commander's home).

GLOBAL_POSITION_INT, LOCAL_POSITION_NED and ALTITUDE are hot streams: each has an
``_args_*`` method shared by its builder and its ``payload_*`` fast path, so the two
cannot differ (tests/protocol/test_codec_fast.py compares the frames)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.codec import args_packer
from autopilot.mavlink.telemetry.view import TelemetryView
from autopilot.msg.estimate import Quat, Vec3

_GPI = mav.MAVLink_global_position_int_message
_LPN = mav.MAVLink_local_position_ned_message
_ALT = mav.MAVLink_altitude_message
_GPI_PACK = _GPI.unpacker.pack
_LPN_PACK = _LPN.unpacker.pack
_ALT_PACK = _ALT.unpacker.pack
_VFR = mav.MAVLink_vfr_hud_message
_VFR_PACK = args_packer(_VFR)


def body_velocity(quat_wxyz: Quat, vel_ned_m_s: Vec3) -> Vec3:
    """v_body = R^T v_earth with R the body->earth rotation of ``quat_wxyz``."""
    w, x, y, z = quat_wxyz
    vn, ve, vd = vel_ned_m_s
    r00 = 1 - 2 * (y * y + z * z)
    r01 = 2 * (x * y - w * z)
    r02 = 2 * (x * z + w * y)
    r10 = 2 * (x * y + w * z)
    r11 = 1 - 2 * (x * x + z * z)
    r12 = 2 * (y * z - w * x)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    return (
        r00 * vn + r10 * ve + r20 * vd,
        r01 * vn + r11 * ve + r21 * vd,
        r02 * vn + r12 * ve + r22 * vd,
    )


class PositionTelemetry:
    """Builders of the position messages over one view."""

    __slots__ = ("_commander", "_est", "_home_alt_m", "_origin", "v")

    def __init__(self, view: TelemetryView) -> None:
        self.v = view
        self._est = view.estimate
        self._commander = view.commander
        self._origin = view.origin
        self._home_alt_m = view.origin.alt_m

    # ---------------------------------------------------------------- global
    def _args_global_position_int(self, sim_us: int) -> tuple[int, ...]:
        est = self._est()
        n, e, d = est.pos_ned_m
        lat, lon, alt = self._origin.to_geodetic(n, e, d)
        rel = -(d - self._commander.home_ned_m[2])
        vn, ve, vd = est.vel_ned_m_s
        hdg = math.degrees(est.yaw_rad) % 360.0
        return (
            sim_us // 1000 & 0xFFFFFFFF,
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000),
            round(rel * 1000),
            round(vn * 100),
            round(ve * 100),
            round(vd * 100),
            round(hdg * 100) % 36000,
        )

    def global_position_int(self, sim_us: int) -> mav.MAVLink_message:
        return _GPI(*self._args_global_position_int(sim_us))

    def payload_global_position_int(self, sim_us: int) -> bytes:
        return _GPI_PACK(*self._args_global_position_int(sim_us))

    # ----------------------------------------------------------------- local
    def _args_local_position_ned(self, sim_us: int) -> tuple[float, ...]:
        est = self._est()
        return (sim_us // 1000 & 0xFFFFFFFF, *est.pos_ned_m, *est.vel_ned_m_s)

    def local_position_ned(self, sim_us: int) -> mav.MAVLink_message:
        return _LPN(*self._args_local_position_ned(sim_us))

    def payload_local_position_ned(self, sim_us: int) -> bytes:
        return _LPN_PACK(*self._args_local_position_ned(sim_us))

    def odometry(self, sim_us: int) -> mav.MAVLink_message:
        """The estimate; with the EKF its variances fill the covariance diagonals
        (pose: position, then the attitude error about north, east, down; velocity: NED
        velocity variances, as the EKF holds them), the rest is 0 (not NaN: known)."""
        est = self._est()
        var = self.v.estimator.variances()
        if var is None:  # truth mode: no covariance (NaN in the first element)
            pose = [math.nan] * 21
            twist = [math.nan] * 21
            kind = mav.MAV_ESTIMATOR_TYPE_NAIVE
        else:
            pose = [0.0] * 21
            twist = [0.0] * 21
            for k, i in zip((0, 6, 11, 15, 18, 20), range(6), strict=True):
                pose[k] = var[i] if i < 3 else var[6 + i - 3]
            for k, i in zip((0, 6, 11), range(3), strict=True):
                twist[k] = var[3 + i]
            twist[15] = twist[18] = twist[20] = math.nan  # no angular-rate covariance
            kind = mav.MAV_ESTIMATOR_TYPE_AUTOPILOT
        return mav.MAVLink_odometry_message(
            sim_us,
            mav.MAV_FRAME_LOCAL_NED,
            mav.MAV_FRAME_BODY_FRD,
            *est.pos_ned_m,
            list(est.quat_wxyz),
            *body_velocity(est.quat_wxyz, est.vel_ned_m_s),
            *est.rates_body_rad_s,
            pose,
            twist,
            0,
            kind,
            100 if est.local_position_valid else 0,
        )

    # -------------------------------------------------------------- altitude
    def _args_altitude(self, sim_us: int) -> tuple[float, ...]:
        d = self._est().pos_ned_m[2]
        amsl = self._home_alt_m - d
        rel = -(d - self._commander.home_ned_m[2])
        return (sim_us, amsl, amsl, -d, rel, math.nan, -d)

    def altitude(self, sim_us: int) -> mav.MAVLink_message:
        return _ALT(*self._args_altitude(sim_us))

    def payload_altitude(self, sim_us: int) -> bytes:
        return _ALT_PACK(*self._args_altitude(sim_us))

    def _args_vfr_hud(self, sim_us: int) -> tuple[object, ...]:
        est = self._est()
        vn, ve, vd = est.vel_ned_m_s
        gs = math.hypot(vn, ve)
        hdg = round(math.degrees(est.yaw_rad)) % 360
        thr = round(100 * max(0.0, min(1.0, self.v.controller.thrust_target)))
        amsl = self._home_alt_m - est.pos_ned_m[2]
        return (gs, gs, hdg, thr, amsl, -vd)

    def vfr_hud(self, sim_us: int) -> mav.MAVLink_message:
        return _VFR(*self._args_vfr_hud(sim_us))

    def payload_vfr_hud(self, sim_us: int) -> bytes:
        return _VFR_PACK(self._args_vfr_hud(sim_us))

    def home_position(self, sim_us: int) -> mav.MAVLink_message | None:
        c = self._commander
        if not c.home_valid:
            return None
        hn, he, hd = c.home_ned_m
        return mav.MAVLink_home_position_message(
            round(c.home_lat_deg * 1e7),
            round(c.home_lon_deg * 1e7),
            round(c.home_alt_m * 1000),
            hn,
            he,
            hd,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            sim_us,
        )

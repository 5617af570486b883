"""The stack's gimbal control (PX4's gimbal manager): MAVLink gimbal commands, mission items,
a region of interest and the follow task's aim become a
:class:`~autopilot.msg.camera.GimbalTarget`, which the gimbal device (sim/gimbal.py in
SITL) slews to.

Targets come from MAV_CMD_DO_MOUNT_CONTROL (205) or MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW
(1000) through :func:`target_from_mount_control` / :func:`target_from_gimbal_pitchyaw`, or
from a region of interest (MAV_CMD_DO_SET_ROI_LOCATION 195, cleared by DO_SET_ROI_NONE 197
or by any later gimbal command: the newest wins): :meth:`GimbalController.aim` points at it
from the estimated position (:func:`target_toward`). Gimbal Protocol v2 setpoints arrive
through autopilot/mavlink/gimbal_manager.py: angles as 1000 does, rates through
:meth:`GimbalController.set_rates` (integrated by :meth:`GimbalController.step`). Angles
follow MAVLink: pitch positive up (-90 deg = nadir), yaw positive to the right, relative to
the vehicle unless yaw-locked to north.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

from autopilot.lib.geodesy import wrap_pi
from autopilot.msg.camera import GimbalAttitude, GimbalTarget

MAV_CMD_DO_SET_ROI_LOCATION: Final = 195
MAV_CMD_DO_SET_ROI_NONE: Final = 197
MAV_CMD_DO_MOUNT_CONTROL: Final = 205
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: Final = 1000

MAV_MOUNT_MODE_RETRACT: Final = 0
MAV_MOUNT_MODE_NEUTRAL: Final = 1
MAV_MOUNT_MODE_MAVLINK_TARGETING: Final = 2

GIMBAL_MANAGER_FLAGS_RETRACT: Final = 1
GIMBAL_MANAGER_FLAGS_NEUTRAL: Final = 2
GIMBAL_MANAGER_FLAGS_YAW_LOCK: Final = 16
GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME: Final = 64

NADIR_PITCH_RAD: Final = math.radians(-90.0)
"""Power-on target (and the gimbal device's power-on pitch): ready for a survey."""
ROI_MIN_RANGE_M: Final = 0.5
"""Closer than this horizontally, the ROI is straight down: nadir, yaw kept."""
PITCH_MIN_RAD: Final = math.radians(-90.0)
PITCH_MAX_RAD: Final = math.radians(30.0)
"""The gimbal's pitch range (sim/gimbal.py's default limits; GIMBAL_MANAGER_INFORMATION)."""
MAX_RATE_RAD_S: Final = math.radians(90.0)
"""Fastest commanded angular rate (the device's slew limit): larger rate commands clip."""

Vec3 = tuple[float, float, float]


def _finite_or(value: float, fallback: float) -> float:
    return value if math.isfinite(value) else fallback


def _clip(x: float, limit: float) -> float:
    return limit if x > limit else (-limit if x < -limit else x)


def _current_earth_yaw(current: GimbalTarget, vehicle_yaw_rad: float) -> float:
    return current.yaw_rad if current.yaw_lock else wrap_pi(current.yaw_rad + vehicle_yaw_rad)


def target_from_mount_control(
    params7: Sequence[float], current: GimbalTarget, neutral_pitch_rad: float = 0.0
) -> GimbalTarget | None:
    """New target for MAV_CMD_DO_MOUNT_CONTROL (205), or None if the mode is unsupported.

    param1 pitch (deg), param3 yaw (deg, relative to the vehicle), param7 MAV_MOUNT_MODE.
    RETRACT and NEUTRAL point forward and level; MAVLINK_TARGETING sets the angles (NaN
    keeps the current one). GPS point, RC, sysid and home tracking are not modelled (None:
    the caller answers MAV_RESULT_UNSUPPORTED). Roll (param2) is ignored: roll is held level.
    """
    if len(params7) < 7:
        return None
    mode = params7[6]
    if not math.isfinite(mode):
        return None
    mode_i = round(mode)
    if mode_i in (MAV_MOUNT_MODE_RETRACT, MAV_MOUNT_MODE_NEUTRAL):
        return GimbalTarget(neutral_pitch_rad, 0.0)
    if mode_i != MAV_MOUNT_MODE_MAVLINK_TARGETING:
        return None
    pitch = _finite_or(math.radians(params7[0]), current.pitch_rad)
    if current.yaw_lock:  # 205 yaw is vehicle-relative: unlock only if a yaw is given
        if not math.isfinite(params7[2]):
            return GimbalTarget(pitch, current.yaw_rad, True)
        return GimbalTarget(pitch, math.radians(params7[2]))
    return GimbalTarget(pitch, _finite_or(math.radians(params7[2]), current.yaw_rad))


def target_from_gimbal_pitchyaw(
    params7: Sequence[float],
    current: GimbalTarget,
    vehicle_yaw_rad: float = 0.0,
    neutral_pitch_rad: float = 0.0,
) -> GimbalTarget | None:
    """New target for MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW (1000), or None if refused.

    param1 pitch (deg, NaN: keep), param2 yaw (deg, NaN: keep), param5 GIMBAL_MANAGER_FLAGS.
    YAW_LOCK or YAW_IN_EARTH_FRAME: yaw is from north; otherwise relative to the vehicle.
    RETRACT / NEUTRAL flags take precedence (forward and level). Rate-only commands (angles
    NaN, params 3-4 set) are not modelled: the target stays. ``vehicle_yaw_rad`` converts
    a kept yaw when the frame changes. Non-finite flags are refused.
    """
    if len(params7) < 5 or not math.isfinite(params7[4]) or params7[4] < 0:
        return None
    flags = int(params7[4])
    if flags & (GIMBAL_MANAGER_FLAGS_RETRACT | GIMBAL_MANAGER_FLAGS_NEUTRAL):
        return GimbalTarget(neutral_pitch_rad, 0.0)
    lock = bool(flags & (GIMBAL_MANAGER_FLAGS_YAW_LOCK | GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME))
    pitch = _finite_or(math.radians(params7[0]), current.pitch_rad)
    if math.isfinite(params7[1]):
        yaw = wrap_pi(math.radians(params7[1]))
    elif lock == current.yaw_lock:
        yaw = current.yaw_rad
    elif lock:  # keep pointing where it points, now held against north
        yaw = _current_earth_yaw(current, vehicle_yaw_rad)
    else:
        yaw = wrap_pi(current.yaw_rad - vehicle_yaw_rad)
    return GimbalTarget(pitch, yaw, lock)


def target_toward(pos_ned_m: Vec3, roi_ned_m: Vec3, current: GimbalTarget) -> GimbalTarget:
    """Yaw-locked target pointing from ``pos_ned_m`` at ``roi_ned_m`` (NED about home):
    yaw = atan2(de, dn) from north, pitch = atan2(-dd, horizontal range) (an ROI 40 m
    below at 40 m range: -45 deg). Within :data:`ROI_MIN_RANGE_M`: nadir, yaw kept."""
    dn = roi_ned_m[0] - pos_ned_m[0]
    de = roi_ned_m[1] - pos_ned_m[1]
    dd = roi_ned_m[2] - pos_ned_m[2]
    r = math.hypot(dn, de)
    if r < ROI_MIN_RANGE_M:
        return GimbalTarget(NADIR_PITCH_RAD, current.yaw_rad, current.yaw_lock)
    return GimbalTarget(math.atan2(-dd, r), math.atan2(de, dn), True)


class GimbalController:
    """Holds the commanded target and the gimbal's last reported angles; ``command`` is the
    commander's ``GimbalPort`` (the follow task aims through it)."""

    __slots__ = (
        "attitude",
        "neutral_pitch_rad",
        "rate_since_us",
        "rates_rad_s",
        "roi_ned_m",
        "target",
    )

    def __init__(self, initial: GimbalTarget | None = None, neutral_pitch_rad: float = 0.0) -> None:
        self.target = initial if initial is not None else GimbalTarget(NADIR_PITCH_RAD, 0.0)
        self.neutral_pitch_rad = neutral_pitch_rad
        """NEUTRAL / RETRACT: forward and level, as MAVLink defines neutral."""
        self.attitude = GimbalAttitude(0, self.target.pitch_rad, self.target.yaw_rad)
        """The gimbal device's latest report (until the first: the power-on target)."""
        self.roi_ned_m: Vec3 | None = None
        """The region of interest :meth:`aim` points at (NED about home), if one is set."""
        self.rates_rad_s: tuple[float, float] | None = None
        """(pitch, yaw) rate the target moves at (Gimbal Protocol v2 rate control), if any."""
        self.rate_since_us = 0
        """Time the target was last advanced by the rates (:meth:`step`)."""

    def command(self, command_id: int, params7: Sequence[float], vehicle_yaw_rad: float) -> bool:
        """Apply a 205 / 1000 command; False if refused (unsupported mode or command)."""
        cur = self.target
        neutral = self.neutral_pitch_rad
        if command_id == MAV_CMD_DO_MOUNT_CONTROL:
            new = target_from_mount_control(params7, cur, neutral)
        elif command_id == MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:
            new = target_from_gimbal_pitchyaw(params7, cur, vehicle_yaw_rad, neutral)
        else:
            new = None
        if new is None:
            return False
        self.target = new
        self.roi_ned_m = None  # the newest command wins
        self.rates_rad_s = None
        return True

    def set_rates(self, pitch_rate_rad_s: float, yaw_rate_rad_s: float, now_us: int) -> bool:
        """Move the target at these rates from ``now_us`` on, until the next command (PX4
        integrates a rate setpoint the same way); NaN: that axis holds. False (nothing
        changes) if neither rate is finite. Rates clip at :data:`MAX_RATE_RAD_S`; the yaw
        frame stays the target's."""
        pr = _clip(pitch_rate_rad_s, MAX_RATE_RAD_S) if math.isfinite(pitch_rate_rad_s) else 0.0
        yr = _clip(yaw_rate_rad_s, MAX_RATE_RAD_S) if math.isfinite(yaw_rate_rad_s) else 0.0
        if not (math.isfinite(pitch_rate_rad_s) or math.isfinite(yaw_rate_rad_s)):
            return False
        self.step(now_us)
        self.roi_ned_m = None
        self.rates_rad_s = (pr, yr) if (pr or yr) else None
        self.rate_since_us = now_us
        return True

    def step(self, now_us: int) -> None:
        """Advance the target by the commanded rates to ``now_us`` (cheap when none):
        pitch clamps to [:data:`PITCH_MIN_RAD`, :data:`PITCH_MAX_RAD`], yaw wraps."""
        rates = self.rates_rad_s
        if rates is None:
            return
        dt_s = (now_us - self.rate_since_us) * 1e-6
        if dt_s <= 0.0:
            return
        self.rate_since_us = now_us
        t = self.target
        pitch = min(PITCH_MAX_RAD, max(PITCH_MIN_RAD, t.pitch_rad + rates[0] * dt_s))
        self.target = GimbalTarget(pitch, wrap_pi(t.yaw_rad + rates[1] * dt_s), t.yaw_lock)

    def set_roi(self, roi_ned_m: Vec3 | None) -> None:
        """Point at ``roi_ned_m`` from now on (None: stop, the target stays where it is)."""
        self.roi_ned_m = roi_ned_m

    def aim(self, pos_ned_m: Vec3) -> None:
        """With an ROI set, retarget at it from the (estimated) position ``pos_ned_m``."""
        if self.roi_ned_m is not None:
            self.target = target_toward(pos_ned_m, self.roi_ned_m, self.target)

    def on_attitude(self, attitude: GimbalAttitude) -> None:
        """The gimbal device reported its angles."""
        self.attitude = attitude

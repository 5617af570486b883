"""A 2-axis (pitch, yaw) earth-stabilised camera gimbal with slew-rate limited axes.

The gimbal holds the camera level in roll and at a commanded pitch against the horizon
whatever the body does (its own IMU and motors compensate body roll and pitch, as a
stabilised gimbal does; compensation is taken as perfect). Yaw is either relative to the
vehicle heading (FOLLOW, MAVLink's default) or locked to north (YAW_LOCK). Hence the
camera's earth-frame orientation is::

    yaw_earth = vehicle_yaw + gimbal_yaw_rel      pitch_earth = gimbal_pitch      roll = 0

Angles follow MAVLink: pitch positive up (-90 deg = nadir), yaw positive to the right.
Targets come from MAV_CMD_DO_MOUNT_CONTROL (205) or MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW
(1000) through :func:`target_from_mount_control` / :func:`target_from_gimbal_pitchyaw`;
each axis then moves toward its target at no more than the slew rate (:func:`step`).
Plain floats: a step costs about a microsecond.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from autopilot.lib.geodesy import wrap_pi

MAV_CMD_DO_MOUNT_CONTROL = 205
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW = 1000

MAV_MOUNT_MODE_RETRACT = 0
MAV_MOUNT_MODE_NEUTRAL = 1
MAV_MOUNT_MODE_MAVLINK_TARGETING = 2

GIMBAL_MANAGER_FLAGS_RETRACT = 1
GIMBAL_MANAGER_FLAGS_NEUTRAL = 2
GIMBAL_MANAGER_FLAGS_YAW_LOCK = 16
GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME = 64


@dataclass(frozen=True, slots=True)
class GimbalParams:
    """Mechanical limits and the pose the gimbal starts in."""

    slew_rate_rad_s: float = math.radians(90.0)
    """Per-axis angular speed limit (brushless gimbals: 60-180 deg/s)."""
    pitch_min_rad: float = math.radians(-90.0)
    pitch_max_rad: float = math.radians(30.0)
    yaw_limit_rad: float = math.pi
    """Relative yaw is clamped to +-this (pi: free to point anywhere)."""
    neutral_pitch_rad: float = 0.0
    """NEUTRAL / RETRACT: forward and level, as MAVLink defines neutral."""
    initial_pitch_rad: float = math.radians(-90.0)
    """Power-on pitch: nadir, ready for a survey without any gimbal item."""


@dataclass(frozen=True, slots=True)
class GimbalTarget:
    """Where the gimbal is told to point."""

    pitch_rad: float
    """Against the horizon (stabilised), positive up."""
    yaw_rad: float
    """Relative to the vehicle heading, or to north when ``yaw_lock``."""
    yaw_lock: bool = False


@dataclass(frozen=True, slots=True)
class GimbalState:
    """The gimbal's actual angles (what its encoders report) and its target."""

    pitch_rad: float
    """Earth-frame pitch of the optical axis, positive up."""
    yaw_rad: float
    """Relative to the vehicle heading, positive right."""
    target: GimbalTarget


def initial_state(params: GimbalParams) -> GimbalState:
    p = params.initial_pitch_rad
    return GimbalState(p, 0.0, GimbalTarget(p, 0.0))


def _finite_or(value: float, fallback: float) -> float:
    return value if math.isfinite(value) else fallback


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


def _toward(value: float, goal: float, max_step: float) -> float:
    if goal > value + max_step:
        return value + max_step
    if goal < value - max_step:
        return value - max_step
    return goal


def step(
    state: GimbalState, params: GimbalParams, dt_s: float, vehicle_yaw_rad: float = 0.0
) -> GimbalState:
    """Advance the gimbal by ``dt_s``: each axis slews toward its (clamped) target.

    The yaw axis turns the short way round unless the yaw limit is below pi. Under
    YAW_LOCK the relative target follows the vehicle's heading, so a yawing vehicle
    makes the gimbal counter-rotate (still within the slew rate).
    """
    tgt = state.target
    goal_pitch = min(params.pitch_max_rad, max(params.pitch_min_rad, tgt.pitch_rad))
    goal_yaw = wrap_pi(tgt.yaw_rad - vehicle_yaw_rad) if tgt.yaw_lock else wrap_pi(tgt.yaw_rad)
    if goal_pitch == state.pitch_rad and goal_yaw == state.yaw_rad:
        return state  # settled: the common case, no allocation
    max_step = params.slew_rate_rad_s * dt_s
    pitch = _toward(state.pitch_rad, goal_pitch, max_step)
    lim = params.yaw_limit_rad
    if lim >= math.pi:
        yaw = wrap_pi(state.yaw_rad + _toward(0.0, wrap_pi(goal_yaw - state.yaw_rad), max_step))
    else:
        yaw = _toward(state.yaw_rad, min(lim, max(-lim, goal_yaw)), max_step)
    return GimbalState(pitch, yaw, tgt)


def with_target(state: GimbalState, target: GimbalTarget) -> GimbalState:
    return replace(state, target=target)


def camera_orientation(state: GimbalState, vehicle_yaw_rad: float) -> tuple[float, float]:
    """Earth-frame (yaw, pitch) of the optical axis, rad: body yaw + gimbal yaw, gimbal pitch."""
    return wrap_pi(vehicle_yaw_rad + state.yaw_rad), state.pitch_rad


class Gimbal:
    """Mutable holder around the pure functions, for the runner: ``command`` then ``step``."""

    __slots__ = ("params", "state")

    def __init__(self, params: GimbalParams | None = None) -> None:
        self.params = params if params is not None else GimbalParams()
        self.state = initial_state(self.params)

    def command(self, command_id: int, params7: Sequence[float], vehicle_yaw_rad: float) -> bool:
        """Apply a 205 / 1000 command; False if refused (unsupported mode or command)."""
        cur = self.state.target
        neutral = self.params.neutral_pitch_rad
        if command_id == MAV_CMD_DO_MOUNT_CONTROL:
            new = target_from_mount_control(params7, cur, neutral)
        elif command_id == MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:
            new = target_from_gimbal_pitchyaw(params7, cur, vehicle_yaw_rad, neutral)
        else:
            new = None
        if new is None:
            return False
        self.state = with_target(self.state, new)
        return True

    def step(self, dt_s: float, vehicle_yaw_rad: float = 0.0) -> GimbalState:
        self.state = step(self.state, self.params, dt_s, vehicle_yaw_rad)
        return self.state

    def orientation(self, vehicle_yaw_rad: float) -> tuple[float, float]:
        return camera_orientation(self.state, vehicle_yaw_rad)

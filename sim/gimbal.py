"""The gimbal's mechanics: a 2-axis (pitch, yaw) earth-stabilised camera gimbal with
slew-rate limited axes (the simulator side; commands are parsed by the flight stack's
gimbal controller, autopilot/payload/gimbal_control.py, which sends a
:class:`~autopilot.msg.camera.GimbalTarget`).

The gimbal holds the camera level in roll and at a commanded pitch against the horizon
whatever the body does (its own IMU and motors compensate body roll and pitch, as a
stabilised gimbal does; compensation is taken as perfect). Yaw is either relative to the
vehicle heading (FOLLOW, MAVLink's default) or locked to north (YAW_LOCK). Hence the
camera's earth-frame orientation is::

    yaw_earth = vehicle_yaw + gimbal_yaw_rel      pitch_earth = gimbal_pitch      roll = 0

Angles follow MAVLink: pitch positive up (-90 deg = nadir), yaw positive to the right.
Each axis moves toward its target at no more than the slew rate (:func:`step`); the
encoder angles go back to the stack as :class:`~autopilot.msg.camera.GimbalAttitude`.
Plain floats: a step costs about a microsecond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from autopilot.lib.geodesy import wrap_pi
from autopilot.msg.camera import GimbalAttitude, GimbalTarget


@dataclass(frozen=True, slots=True)
class GimbalParams:
    """Mechanical limits and the pose the gimbal starts in."""

    slew_rate_rad_s: float = math.radians(90.0)
    """Per-axis angular speed limit (brushless gimbals: 60-180 deg/s)."""
    pitch_min_rad: float = math.radians(-90.0)
    pitch_max_rad: float = math.radians(30.0)
    yaw_limit_rad: float = math.pi
    """Relative yaw is clamped to +-this (pi: free to point anywhere)."""
    initial_pitch_rad: float = math.radians(-90.0)
    """Power-on pitch: nadir, ready for a survey without any gimbal item."""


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
    """Mutable holder around the pure functions, for the composition root: ``set_target``
    (the stack's command), ``step``, then ``attitude`` (what the gimbal reports)."""

    __slots__ = ("params", "state")

    def __init__(self, params: GimbalParams | None = None) -> None:
        self.params = params if params is not None else GimbalParams()
        self.state = initial_state(self.params)

    def set_target(self, target: GimbalTarget) -> None:
        """The commanded target (the same object every step until the next command)."""
        if target is not self.state.target:
            self.state = with_target(self.state, target)

    def step(self, dt_s: float, vehicle_yaw_rad: float = 0.0) -> GimbalState:
        self.state = step(self.state, self.params, dt_s, vehicle_yaw_rad)
        return self.state

    def attitude(self, time_us: int) -> GimbalAttitude:
        """The encoder angles as the gimbal reports them."""
        return GimbalAttitude(time_us, self.state.pitch_rad, self.state.yaw_rad)

    def orientation(self, vehicle_yaw_rad: float) -> tuple[float, float]:
        return camera_orientation(self.state, vehicle_yaw_rad)

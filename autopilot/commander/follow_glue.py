"""Follow Target glue: the commander's side of payload/fire_tracking.py.

Holds what Follow Target flies with — the task while the mode is active, the last
FOLLOW_TARGET a ground station sent, the payload's detections (the fire-front source) and
its gimbal — and steps the task, aiming the gimbal and collecting its texts.
"""

from __future__ import annotations

from typing import Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.commander_events import SEV_INFO, Outbound, StatusText
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import Setpoint
from autopilot.params.registry import ParamStore
from autopilot.payload.fire_tracking import (
    DetectionSource,
    FollowConfig,
    FollowTargetTask,
    GcsTarget,
    GimbalPort,
    gimbal_command_params,
    target_from_follow_target,
)

Vec3 = tuple[float, float, float]
MAV_CMD_DO_MOUNT_CONTROL: Final = 1000  # the gimbal command the task's aim is sent as


class FollowGlue:
    """Follow Target's inputs and its running task (None outside the mode)."""

    __slots__ = ("detections", "gimbal", "target", "task")

    def __init__(self) -> None:
        self.task: FollowTargetTask | None = None
        self.target: GcsTarget | None = None
        self.detections: DetectionSource | None = None
        self.gimbal: GimbalPort | None = None

    def attach(self, detections: DetectionSource, gimbal: GimbalPort) -> None:
        self.detections = detections
        self.gimbal = gimbal

    def on_follow_target(self, msg: object, origin: GeoOrigin, peer_us: int) -> None:
        """A FOLLOW_TARGET message: the ground station's target, when it parses."""
        target = target_from_follow_target(msg, origin, peer_us)
        if target is not None:
            self.target = target

    def start(self, params: ParamStore, est: Estimate, origin: GeoOrigin) -> None:
        self.task = FollowTargetTask(FollowConfig.from_params(params), est, origin)

    def step(
        self,
        task: FollowTargetTask,
        est: Estimate,
        now_us: int,
        dt_s: float,
        home_ned_m: Vec3,
        peer_us: int,
        outbox: list[Outbound],
    ) -> Setpoint:
        """One tick of ``task``: its setpoint; the gimbal aimed, its texts to ``outbox``."""
        src = self.detections
        out = task.step(
            est, now_us, dt_s, home_ned_m, self.target, peer_us,
            src.records if src is not None else (),
        )  # fmt: skip
        if out.aim is not None and self.gimbal is not None:
            aim = gimbal_command_params(*out.aim)
            self.gimbal.command(MAV_CMD_DO_MOUNT_CONTROL, aim, est.yaw_rad)
        for text in out.texts:
            outbox.append(StatusText(SEV_INFO, text))
        return out.setpoint

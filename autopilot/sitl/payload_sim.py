"""The payload's devices on the simulator side: the gimbal mechanics and the thermal camera,
stepped on the true state, with the truth of every hot spot kept for the logs.

The composition root (autopilot/sitl/vehicle.py) moves the messages: the stack's gimbal
target in (:class:`~autopilot.msg.camera.GimbalTarget`), the gimbal's reported angles and
the camera's frames out (:class:`~autopilot.msg.camera.GimbalAttitude`,
:class:`~autopilot.msg.camera.CameraFrame`). The truth of each frame's hot spots (false
alarm or fire, true ground point) stays here and goes to detections_truth.csv, keyed by
frame time and hot-spot index, for scoring (autopilot/tools/detection_truth.py).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Final

import numpy as np

from autopilot.msg.camera import CameraFrame, GimbalAttitude, GimbalTarget
from autopilot.msg.estimate import Estimate
from autopilot.payload.payload import FirePayload
from sim.gimbal import Gimbal, GimbalParams, with_target
from sim.gimbal import step as gimbal_step
from sim.thermal_camera import (
    FireField,
    HotSpotTruth,
    ThermalCamera,
    ThermalCameraParams,
    camera_pose,
    save_truth_csv,
)

GIMBAL_STEP_US: Final = 20_000
"""The gimbal device's control period (it reports its angles then, when they changed)."""
_GIMBAL_STEP_S: Final = GIMBAL_STEP_US * 1e-6
TRUTH_FILE: Final = "detections_truth.csv"

Vec3 = tuple[float, float, float]
Terrain = Callable[[float, float], float]
"""(n_m, e_m) -> true ground height, metres up from home's ground."""


def flat(n_m: float, e_m: float) -> float:
    return 0.0


class PayloadSim:
    """Gimbal mechanics + thermal camera over the true fire and ground; :meth:`tick` once
    per outer tick with the stack's payload (or ``step_gimbal`` and ``capture`` apart)."""

    def __init__(
        self,
        fire: FireField | None,
        rng: np.random.Generator,
        terrain: Terrain = flat,
        camera: ThermalCameraParams | None = None,
        gimbal: GimbalParams | None = None,
    ) -> None:
        self.fire = fire
        self.terrain = terrain
        self.camera_params = camera if camera is not None else ThermalCameraParams()
        self.camera = ThermalCamera(self.camera_params, rng)
        self.gimbal = Gimbal(gimbal)
        self.truth: list[HotSpotTruth] = []
        """One row per hot spot of every frame delivered, in order."""
        self._next_gimbal_us = 0

    def step_gimbal(
        self, now_us: int, target: GimbalTarget, true_yaw_rad: float
    ) -> GimbalAttitude | None:
        """Take the stack's target and advance the mechanics when a step is due; the
        gimbal's report when its angles or target changed (None otherwise: settled, the
        common case, costs no allocation)."""
        if now_us < self._next_gimbal_us:
            return None
        self._next_gimbal_us = now_us + GIMBAL_STEP_US
        g = self.gimbal
        before = g.state
        if target is not before.target:  # Gimbal.set_target and .step, inlined: per tick
            g.state = with_target(before, target)
        g.state = gimbal_step(g.state, g.params, _GIMBAL_STEP_S, true_yaw_rad)
        return None if g.state is before else g.attitude(now_us)

    def capture(
        self, now_us: int, true_pos_ned_m: Vec3, true_yaw_rad: float, ground_up_m: float
    ) -> CameraFrame | None:
        """A detector frame from the true pose over the true ground height (None: the
        world has no fire, nothing is simulated); its truth is kept in :attr:`truth`."""
        if self.fire is None:
            return None
        g = self.gimbal.state
        pose = camera_pose(true_pos_ned_m, true_yaw_rad, g.yaw_rad, g.pitch_rad)
        frame, truth = self.camera.measure(
            now_us, pose, ground_up_m, self.fire, self.gimbal.attitude(now_us)
        )
        self.truth.extend(truth)
        return frame

    def tick(
        self,
        stack: FirePayload,
        now_us: int,
        true_pos_ned_m: Vec3,
        true_yaw_rad: float,
        est: Estimate,
        airborne: bool,
    ) -> None:
        """One outer tick of the payload loop: the stack's gimbal target -> the gimbal ->
        its report -> the stack; a frame from the camera when the stack triggers one."""
        att = self.step_gimbal(now_us, stack.gimbal.target, true_yaw_rad)
        if att is not None:
            stack.on_gimbal_attitude(att)
        if stack.update(now_us, est, airborne):
            ground = self.terrain(true_pos_ned_m[0], true_pos_ned_m[1])
            frame = self.capture(now_us, true_pos_ned_m, true_yaw_rad, ground)
            if frame is not None:
                stack.on_frame(frame, est)

    def save_truth(self, log_dir: Path) -> Path:
        return save_truth_csv(log_dir / TRUTH_FILE, self.truth)

"""The stack's own pinhole model of its camera: pixel -> NED ray -> ground point.

Built on :class:`~autopilot.msg.camera.CameraInfo` (the data sheet the composition root
hands over), never on the simulator's camera. Frames as the camera's: x along the optical
axis, y to the image right, z to the image bottom; earth orientation yaw psi then pitch
theta (MAVLink gimbal angles, -90 deg = nadir), roll 0 (stabilised gimbal):
R_cam->ned = Rz(psi) Ry(theta). Pixels: continuous (u, v), image centre (width / 2,
height / 2), no distortion. See docs/thermal_camera.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.msg.camera import CameraInfo, GimbalAttitude
from autopilot.msg.estimate import Estimate

Vec3 = tuple[float, float, float]
PointNE = tuple[float, float]


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Position of the camera (NED about home) and earth orientation of its optical axis."""

    pos_ned_m: Vec3
    yaw_rad: float
    pitch_rad: float


def camera_pose(
    pos_ned_m: Vec3, vehicle_yaw_rad: float, gimbal_yaw_rad: float, gimbal_pitch_rad: float
) -> CameraPose:
    """Pose of a camera on an earth-stabilised gimbal at the vehicle's position (the
    ~10 cm lever arm is neglected): yaw = vehicle yaw + gimbal yaw, pitch = gimbal pitch."""
    yaw = (vehicle_yaw_rad + gimbal_yaw_rad + math.pi) % (2.0 * math.pi) - math.pi
    return CameraPose(pos_ned_m, yaw, gimbal_pitch_rad)


def estimated_camera_pose(est: Estimate, gimbal: GimbalAttitude) -> CameraPose:
    """The camera pose as the vehicle believes it: estimated position and heading, the
    gimbal's reported angles (it stabilises pitch and roll itself, so only yaw is the
    estimate's)."""
    return camera_pose(est.pos_ned_m, est.yaw_rad, gimbal.yaw_rad, gimbal.pitch_rad)


def pixel_to_ray_ned(
    u_px: float, v_px: float, camera: CameraInfo, yaw_rad: float, pitch_rad: float
) -> Vec3:
    """NED direction (not unit) of the ray through pixel (u, v): R (1, y/x, z/x)."""
    a = (u_px - 0.5 * camera.width_px) / camera.fx_px
    b = (v_px - 0.5 * camera.height_px) / camera.fy_px
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    # columns of Rz(yaw) Ry(pitch): camera x, y, z in NED
    return (
        cy * cp + a * -sy + b * (cy * sp),
        sy * cp + a * cy + b * (sy * sp),
        -sp + a * 0.0 + b * cp,
    )


def ray_to_ground(pos_ned_m: Vec3, ray_ned: Vec3, ground_up_m: float) -> PointNE | None:
    """(n, e) where the ray from ``pos_ned_m`` meets the plane ``up = ground_up_m``; None if
    the ray does not descend or the camera is not above that plane."""
    height_m = -pos_ned_m[2] - ground_up_m
    if height_m <= 0.0 or ray_ned[2] <= 0.0:
        return None
    t = height_m / ray_ned[2]
    return pos_ned_m[0] + t * ray_ned[0], pos_ned_m[1] + t * ray_ned[1]


def pixel_to_ground(
    u_px: float, v_px: float, camera: CameraInfo, pose: CameraPose, ground_up_m: float
) -> PointNE | None:
    """Ground point seen at pixel (u, v) from ``pose`` (flat ground), or None."""
    ray = pixel_to_ray_ned(u_px, v_px, camera, pose.yaw_rad, pose.pitch_rad)
    return ray_to_ground(pose.pos_ned_m, ray, ground_up_m)


def geolocate(
    u_px: float,
    v_px: float,
    camera: CameraInfo,
    pose: CameraPose,
    ground_up_m: float,
) -> PointNE | None:
    """Ground (n, e) of pixel (u, v) seen from ``pose`` over flat ground at ``ground_up_m``
    (metres up from home's ground); None if the ray misses the ground or the hit lies
    beyond the camera's max range."""
    g = pixel_to_ground(u_px, v_px, camera, pose, ground_up_m)
    if g is None:
        return None
    p = pose.pos_ned_m
    r2 = (g[0] - p[0]) ** 2 + (g[1] - p[1]) ** 2 + (p[2] + ground_up_m) ** 2
    return g if r2 <= camera.max_range_m**2 else None

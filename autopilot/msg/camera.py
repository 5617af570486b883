"""Camera and gimbal messages across the boundary: what a thermal camera and a gimbal tell
the flight stack, what the stack tells the gimbal, and the camera's description.

Measurements only, as a real payload delivers them: per detector frame the time, the
gimbal's reported angles (GIMBAL_DEVICE_ATTITUDE_STATUS-like) and the hot spots in image
coordinates. No true position, no false-alarm flag: the simulator keeps that truth in its
own log (``detections_truth.csv``, keyed by frame time and hot-spot index) for scoring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class CameraInfo:
    """The camera as the flight stack knows it (its data sheet / calibration): what the
    geolocation's pinhole model and CAMERA_INFORMATION need. Defaults: FLIR Vue Pro R 640,
    13 mm lens (640 x 512 px, 45 x 35 deg, detector at 2 Hz, evaluated to 500 m)."""

    hfov_rad: float = math.radians(45.0)
    vfov_rad: float = math.radians(35.0)
    width_px: int = 640
    height_px: int = 512
    frame_rate_hz: float = 2.0
    """Rate of the hot-spot detector (not of the video)."""
    max_range_m: float = 500.0
    """Slant range beyond which a hot spot is not geolocated."""

    def __post_init__(self) -> None:
        if not (0.0 < self.hfov_rad < math.pi and 0.0 < self.vfov_rad < math.pi):
            raise ValueError("camera FOV must be in (0, 180) deg")
        if self.width_px < 1 or self.height_px < 1 or self.frame_rate_hz <= 0.0:
            raise ValueError("camera resolution and frame rate must be positive")

    @property
    def fx_px(self) -> float:
        """Focal length in pixels across the image: (width / 2) / tan(hfov / 2)."""
        return 0.5 * self.width_px / math.tan(0.5 * self.hfov_rad)

    @property
    def fy_px(self) -> float:
        return 0.5 * self.height_px / math.tan(0.5 * self.vfov_rad)

    @property
    def frame_interval_us(self) -> int:
        return round(1e6 / self.frame_rate_hz)


@dataclass(frozen=True, slots=True)
class GimbalTarget:
    """Gimbal command, stack -> gimbal (GIMBAL_DEVICE_SET_ATTITUDE-like): where to point."""

    pitch_rad: float
    """Against the horizon (stabilised), positive up; -pi/2 = nadir."""
    yaw_rad: float
    """Relative to the vehicle heading, or to north when ``yaw_lock``."""
    yaw_lock: bool = False


@dataclass(frozen=True, slots=True)
class GimbalAttitude:
    """What the gimbal reports (GIMBAL_DEVICE_ATTITUDE_STATUS-like): its encoder angles."""

    time_us: int
    pitch_rad: float
    """Earth-frame pitch of the optical axis (the gimbal holds it against the horizon)."""
    yaw_rad: float
    """Relative to the vehicle heading, positive right (yaw in vehicle frame)."""


@dataclass(frozen=True, slots=True)
class HotSpot:
    """One hot spot the camera's detector flags, in image coordinates."""

    u_px: float
    """Column, right, in [0, width): pixel i covers [i, i + 1)."""
    v_px: float
    """Row, down, in [0, height)."""
    temperature_k: float
    """Apparent (brightness) temperature of the hottest pixel."""
    confidence: float
    """Detector score in [0, 1]."""


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One detector frame: its time, the gimbal angles it was taken at, its hot spots (the
    index in ``hot_spots`` is the key the simulator's truth log uses)."""

    time_us: int
    gimbal: GimbalAttitude
    hot_spots: tuple[HotSpot, ...]

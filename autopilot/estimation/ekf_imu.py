"""Delta-angle / delta-velocity accumulator: the cheap 250 Hz half of the EKF prediction.

The EKF predicts at ~80-100 Hz on summed IMU increments (as PX4's EKF2 does with its
downsampler), so the per-IMU-sample cost is a dozen float additions. Each sample's rate and
specific force are held over the interval since the previous sample (rectangular rule).
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.estimation.ekf_health import ACCEL_CLIP_M_S2 as _CLIP
from autopilot.msg.sensors import ImuSample

_MAX_DT_S: Final = 0.05
"""A gap longer than this (a paused runner) is not integrated: it would inject a jump."""


class ImuAccumulator:
    """Sums gyro x dt and accel x dt between ``take`` calls (body frame)."""

    __slots__ = (
        "accel",
        "clipped",
        "dax",
        "day",
        "daz",
        "dt_s",
        "dvx",
        "dvy",
        "dvz",
        "gyro",
        "last_us",
        "n",
    )

    def __init__(self) -> None:
        self.dax = self.day = self.daz = 0.0
        self.dvx = self.dvy = self.dvz = 0.0
        self.dt_s = 0.0
        self.n = 0
        self.clipped = 0
        self.clipped = 0
        """Samples of this interval with an axis at the accelerometer's full scale."""
        self.last_us: int | None = None
        self.gyro: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.accel: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def add(self, s: ImuSample) -> bool:
        """Accumulate one sample; False (and nothing summed) for a non-finite or stale one."""
        g = s.gyro_rad_s
        a = s.accel_body_m_s2
        if not math.isfinite(g[0] + g[1] + g[2] + a[0] + a[1] + a[2]):
            return False
        last = self.last_us
        t = s.time_us
        if last is not None and t <= last:
            return False
        self.last_us = t
        self.gyro = g
        self.accel = a
        if last is None:
            return True
        dt = (t - last) * 1e-6
        if dt > _MAX_DT_S:
            return True
        self.dax += g[0] * dt
        self.day += g[1] * dt
        self.daz += g[2] * dt
        self.dvx += a[0] * dt
        self.dvy += a[1] * dt
        self.dvz += a[2] * dt
        self.dt_s += dt
        self.n += 1
        if abs(a[0]) > _CLIP or abs(a[1]) > _CLIP or abs(a[2]) > _CLIP:
            self.clipped += 1
        return True

    def clear(self) -> None:
        self.dax = self.day = self.daz = 0.0
        self.dvx = self.dvy = self.dvz = 0.0
        self.dt_s = 0.0
        self.n = 0
        self.clipped = 0
